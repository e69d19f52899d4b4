#!/bin/bash
# Runs one fault plan with cdhd-launch N times and counts the runs that fail
# (fault_report_check.py, as tests/tool/check_system_faults.sh asserts). A diagnostic for
# rare fault-plan failures (docs/system.md, "Faults"), not a ctest test.
#
#   loop_system_faults.sh BUILD_DIR SOURCE_DIR PLAN_YAML N [OUT_DIR]
#
# Each run's report and node logs stay in OUT_DIR/run-<i> (default: a new temporary folder);
# a line per run (ok / FAIL with the failed assertions), then "passed P of N".
set -u
BUILD=$1
SRC=$2
PLAN=$3
N=$4
OUT=${5:-$(mktemp -d)}
mkdir -p "$OUT"
launch="$BUILD/master/cdhd-launch"
pass=0
for i in $(seq 1 "$N"); do
  dir="$OUT/run-$i"
  domain=$((80 + ($$ + i) % 60))
  "$launch" --system "$SRC/deploy/system/system.yaml" --plan "$PLAN" --report-dir "$dir" \
    --domain "$domain" --quiet --no-fifo >"$dir.out" 2>&1
  rc=$?
  if python3 "$SRC/tests/tool/fault_report_check.py" "$dir/report.json" "$rc" \
    "$SRC/deploy/system" >"$dir.check" 2>&1; then
    pass=$((pass + 1))
    echo "run $i: ok"
  else
    echo "run $i: FAIL: $(grep '^FAIL' "$dir.check" | tr '\n' ' ' | cut -c1-400)"
  fi
done
echo "passed $pass of $N ($(basename "$PLAN"); reports in $OUT)"
[ "$pass" = "$N" ]
