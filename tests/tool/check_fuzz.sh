#!/bin/bash
# libFuzzer runs of tests/fuzz/fuzz_*.cpp: configures and builds a separate clang build
# (-fsanitize=fuzzer,address,undefined; the main g++ build is not touched), then runs every
# target for SECONDS_EACH seconds on a scratch corpus seeded with tests/fuzz/corpus/<target>/
# (the kept seeds are read, never written). Fails on a crash, a sanitizer report, a leak,
# an uncaught exception or a violated invariant; the reproducer is kept under
# FUZZ_BUILD/artifacts/<target>/ and named in the output.
#
#   check_fuzz.sh SOURCE_DIR FUZZ_BUILD_DIR [SECONDS_EACH (20); 0: build only] [TARGET...]
#
# Environment: CDHD_FUZZ_JOBS (2) build jobs; CDHD_FUZZ_RSS_MB (2048) per-input memory limit;
# CDHD_FUZZ_RUN_ONLY=1: use FUZZ_BUILD_DIR as built (the ctest runs after cdhd_fuzz_build).
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
SRC=$(cd "$1" && pwd)
FB=$2
seconds=${3:-20}
shift $(($# < 3 ? $# : 3))
jobs=${CDHD_FUZZ_JOBS:-2}
rss=${CDHD_FUZZ_RSS_MB:-2048}
CXX=${CDHD_FUZZ_CXX:-clang++}
if ! command -v "$CXX" >/dev/null; then
  echo "SKIP: $CXX not found (Debian: clang, libclang-rt-14-dev; deploy/setup.sh installs them)"
  exit 0
fi
mkdir -p "$FB"
FB=$(cd "$FB" && pwd -P)
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
flags="-fsanitize=address,undefined -fsanitize=fuzzer-no-link -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g"
t0=$(date +%s)
if [ "${CDHD_FUZZ_RUN_ONLY:-0}" = 1 ]; then
  [ -f "$FB/CMakeCache.txt" ] || { echo "FAIL: no fuzz build in $FB (run without CDHD_FUZZ_RUN_ONLY)"; exit 1; }
elif ! cmake -S "$SRC" -B "$FB" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$CXX" \
  "${launcher[@]}" -DCDHD_FUZZ=ON -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >"$FB/configure.log" 2>&1; then
  tail -n 30 "$FB/configure.log"
  echo "FAIL: configuring the fuzz build"
  exit 1
fi
if [ "${CDHD_FUZZ_RUN_ONLY:-0}" != 1 ] &&
  ! cmake --build "$FB" -j"$jobs" --target cdhd_fuzz >"$FB/build.log" 2>&1; then
  grep -E "error|Error" "$FB/build.log" | head -n 30
  echo "FAIL: building the fuzz targets"
  exit 1
fi
[ "${CDHD_FUZZ_RUN_ONLY:-0}" = 1 ] || echo "fuzz build: $(($(date +%s) - t0)) s ($FB)"
if [ "$seconds" = 0 ]; then exit 0; fi  # build only (the ctest fixture)
[ $# -gt 0 ] || set -- $(cd "$SRC/tests/fuzz" && ls fuzz_*.cpp | sed 's/\.cpp$//')
status=0
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
for target in "$@"; do
  bin=$FB/tests/fuzz/$target
  seeds=$SRC/tests/fuzz/corpus/$target
  work=$FB/corpus/$target
  art=$FB/artifacts/$target
  mkdir -p "$work" "$art"
  [ -d "$seeds" ] || { echo "FAIL $target: no seed corpus $seeds"; status=1; continue; }
  log=$FB/$target.log
  "$bin" -max_total_time="$seconds" -rss_limit_mb="$rss" -timeout=10 -print_final_stats=1 \
    -artifact_prefix="$art/" "$work" "$seeds" >"$log" 2>&1
  rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n1)
  cov=$(grep -Eo 'cov: [0-9]+' "$log" | tail -n1)
  if [ $rc -eq 0 ]; then
    printf 'ok   %-22s %s s, %s inputs, %s, corpus %s files\n' "$target" "$seconds" "${runs:-?}" \
      "${cov:-cov ?}" "$(ls "$work" | wc -l)"
  else
    status=1
    printf 'FAIL %-22s exit %d; reproducer: %s\n' "$target" "$rc" "$(ls "$art" | head -n1)"
    grep -E "ERROR|runtime error|invariant|SUMMARY|uncaught|terminate" "$log" | head -n 10
    echo "    full log: $log; rerun: $bin $art/<file>"
  fi
done
exit $status
