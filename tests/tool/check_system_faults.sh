#!/bin/bash
# Whole-system fault tests (cdhd-launch with deploy/system/system.yaml and a fault plan):
#   kill   deploy/system/faults_kill.yaml: kill -9 the mapper, the environment, the echo and
#          the robot simulator in turn during contact, each started again 1 s later;
#   freeze deploy/system/faults_freeze.yaml: SIGSTOP every node, the master included, for
#          0.1 s, 1 s and 5 s (SIGCONT after), one at a time.
# Asserted from the report (the budgets from the configs, not from the output):
#  - cdhd-launch exits 0 (every check passed); no crash anywhere: every node's runs exit 0 on
#    the final SIGTERM, the killed runs ended by SIGKILL (137) and nothing else;
#  - each fault of a source: detected when the master's weight of it leaves 1, no earlier
#    than its hold_s (the hold policy: gaps up to hold_s are not felt) and within hold_s plus a
#    load margin; the robot: the mapper reports its peer lost within robot_hold_s (+ margin);
#    the master: a remote node reports the master lost within its hold (+ margin);
#  - pick-up: back at full weight after the restart / SIGCONT, through a fade-in that lasts
#    at least fade_in_s (no resumption at full force) and not much longer;
#  - the largest rendered force change per status period within the plan's step budget, and
#    every cable in [t_min, t_max] over each fault's window (cdhd-launch's checks).
#
# The remote nodes run with normal scheduling (--no-fifo; the master keeps its own loop
# SCHED_FIFO 80 and DDS threads 40, deploy/system/master.yaml): with every process SCHED_FIFO on this 2-core VM the kernel's RT throttling
# (95 % of a CPU) stalled the master's loop for ~100 ms now and then (docs/system.md).
#
#   check_system_faults.sh BUILD_DIR SOURCE_DIR [kill|freeze|all]
# (tests/tool/loop_system_faults.sh runs one plan N times and counts the failures.)
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
WHICH=${3:-all}
launch="$BUILD/master/cdhd-launch"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
domain=$((80 + $$ % 60))
fail=0

run_plan() { # run_plan NAME PLAN
  local name=$1 plan=$2
  "$launch" --system "$SRC/deploy/system/system.yaml" --plan "$plan" --report-dir "$WORK/$name" \
    --domain "$domain" --quiet --no-fifo >"$WORK/$name.out" 2>&1
  local rc=$?
  sed -n '/^faults/,/^checks/p' "$WORK/$name/report.txt" 2>/dev/null
  grep "FAIL\]" "$WORK/$name/report.txt" 2>/dev/null
  python3 "$SRC/tests/tool/fault_report_check.py" "$WORK/$name/report.json" "$rc" \
    "$SRC/deploy/system" || fail=1
}

[ "$WHICH" = kill ] || [ "$WHICH" = all ] && run_plan kill "$SRC/deploy/system/faults_kill.yaml"
[ "$WHICH" = freeze ] || [ "$WHICH" = all ] && run_plan freeze "$SRC/deploy/system/faults_freeze.yaml"
exit $fail
