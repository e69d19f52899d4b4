#!/usr/bin/env bash
# Every C++ source and header follows the checked-in .clang-format.
# Usage: check_format.sh SOURCE_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
cd "$1"
command -v clang-format >/dev/null || { echo "clang-format not installed"; exit 1; }
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' 2>/dev/null || find . -name '*.cpp' -o -name '*.hpp')
bad=$(clang-format --dry-run "${files[@]}" 2>&1 | grep -c 'warning:' || true)
if [ "$bad" != 0 ]; then
  clang-format --dry-run "${files[@]}" 2>&1 | grep 'warning:' | cut -d: -f1 | sort -u | sed 's/^/  not formatted: /'
  echo "FAIL: run clang-format -i on the files above"; exit 1
fi
echo "ok: ${#files[@]} files formatted"
