#!/bin/bash
# Every benchmark binary times what it says: each runs briefly (Google Benchmark, JSON) and
# must exit 0 with no benchmark stopped by an error (a benchmark calls SkipWithError when its
# set-up did not reach the state it times, e.g. a haptic loop that is not ENABLED). The
# master's jitter run must end with the loop rendering (its exit code). Speed is not judged.
#
#   check_benches.sh BENCH_BINARY...
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
fail=0
for bin in "$@"; do
  name=$(basename "$bin")
  args=(--benchmark_min_time=0.01 --benchmark_out="$WORK/$name.json" --benchmark_out_format=json)
  case $name in
    cdhd_bench_master_jitter) args+=(--seconds 0.5 --priority 0 --spin-us 0) ;;
  esac
  "$bin" "${args[@]}" >"$WORK/$name.out" 2>&1
  rc=$?
  if ! python3 - "$WORK/$name.json" "$name" "$rc" <<'PY'; then
import json, sys
name, rc = sys.argv[2], int(sys.argv[3])
try:
    doc = json.load(open(sys.argv[1]))
except (OSError, ValueError):
    doc = {"benchmarks": []}
errors = [b["name"] + ": " + b.get("error_message", "") for b in doc["benchmarks"]
          if b.get("error_occurred")]
ok = rc == 0 and not errors and doc["benchmarks"]
print(("ok   " if ok else "FAIL ") + f"{name}: exit {rc}, {len(doc['benchmarks'])} benchmarks, "
      f"errors {errors or 'none'}")
sys.exit(0 if ok else 1)
PY
    fail=1
    tail -n 30 "$WORK/$name.out"
  fi
done
exit $fail
