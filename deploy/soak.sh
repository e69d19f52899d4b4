#!/bin/bash
# Soak: the whole system (cdhd-launch, deploy/system/system.yaml + soak.yaml) for MINUTES
# minutes (default 10), then the per-minute table, the stability checks and a PNG
# (deploy/tools/soak_report.py). Opt-in: not part of the test command.
#
#   bash deploy/soak.sh [MINUTES] [REPORT_DIR] [--all-fifo] [cdhd-launch options...]
# The remote nodes run with normal scheduling (cdhd-launch --no-fifo; the master keeps its
# loop's SCHED_FIFO 80 and its DDS threads' 40, master.yaml): with every process SCHED_FIFO
# on a machine without isolated CPUs the kernel's RT throttling stalls the master's loop
# (docs/system.md). --all-fifo starts every
# node with its fifo_priority (for a machine with isolated CPUs or sched_rt_runtime_us = -1).
# Exit 0: the launcher's budgets met and the soak stable (RSS, rates, p99 not trending).
set -u
here=$(cd "$(dirname "$0")" && pwd)
minutes=${1:-10}
dir=${2:-cdhd_soak}
shift $(( $# > 2 ? 2 : $# ))
sched=(--no-fifo)
args=()
for a in "$@"; do
  if [ "$a" = --all-fifo ]; then sched=(); else args+=("$a"); fi
done
build=${CDHD_BUILD_DIR:-$here/../build}
launch="$build/master/cdhd-launch"
[ -x "$launch" ] || launch=$(command -v cdhd-launch) || { echo "cdhd-launch not found (build first)"; exit 2; }
py=python3
[ -x /usr/bin/python3 ] && py=/usr/bin/python3   # Debian's, with python3-matplotlib
seconds=$(awk "BEGIN { print $minutes * 60 }")
echo "soak: ${minutes} min of the whole system, report in $dir${sched:+ (remote nodes not SCHED_FIFO: --no-fifo)}"
"$launch" --system "$here/system/system.yaml" --plan "$here/system/soak.yaml" \
  --duration "$seconds" --report-dir "$dir" --quiet "${sched[@]}" "${args[@]}" >"$dir.launch.log" 2>&1
rc=$?
tail -n 40 "$dir/report.txt" 2>/dev/null
"$py" "$here/tools/soak_report.py" "$dir/report.json" --png "$dir/soak.png" --table "$dir/soak.txt"
src=$?
echo "soak: cdhd-launch exit $rc, stability exit $src; $dir/soak.txt, $dir/soak.png"
[ "$rc" -eq 0 ] && [ "$src" -eq 0 ]
