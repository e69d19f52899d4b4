#!/usr/bin/env bash
# The sanitizer run: configures and builds the stack with AddressSanitizer and
# UndefinedBehaviorSanitizer (CDHD_SANITIZE, RelWithDebInfo, ccache) into ./build-asan and
# runs its whole ctest with the vendor suppressions of tests/sanitizer. Fails if a test fails
# or if any process of any test wrote a sanitizer report (build-asan/sanitizer-reports/,
# printed). Arguments go to ctest (e.g. -R master). Environment: CDHD_JOBS build jobs
# (nproc).
set -euo pipefail
cd "$(dirname "$0")/.."
source deploy/ccache_env.sh
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCDHD_SANITIZE=ON "${launcher[@]}"
cmake --build build-asan -j"${CDHD_JOBS:-$(nproc)}"
reports=build-asan/sanitizer-reports
rm -rf "$reports" && mkdir -p "$reports"
status=0
ctest --test-dir build-asan -j1 --timeout 900 --output-on-failure "$@" || status=$?
if compgen -G "$reports/*" >/dev/null; then
  echo "sanitizer reports ($(ls "$reports" | wc -l) files):"
  for f in "$reports"/*; do
    echo "--- $f"
    head -n 60 "$f"
  done
  status=1
else
  echo "no sanitizer report"
fi
exit $status
