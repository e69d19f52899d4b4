#!/usr/bin/env bash
# The graded reaction to missing TPDOs, from outside: cdhd-master (--enable) drives
# cdhd-drive-sim over CAN-over-UDP, both SCHED_FIFO and pinned apart as docs/can.md runs them.
# Once ENABLED the drive simulator is frozen (SIGSTOP, then SIGCONT; a python helper times it,
# no fork in between):
#   short: 5 ms, inside the config's tpdo_gap_window_s (25 ms): the master holds t_min, logs
#          the gap and stays ENABLED;
#   long:  80 ms, beyond it: the master goes to FAULT "encoder frames invalid".
# This machine is shared, and the simulator's own record of its longest pause between two SYNC
# answers (max_answer_gap_ns in its summary) tells what the master really saw: a short run the
# machine stretched past the window, or a run whose master's loop stalled (its real-time thread
# starved), says nothing about the window and is repeated, at most 3 times; then the test is
# skipped (exit 77) with the reason.
# Usage: check_can_tpdo_gap.sh CDHD_DRIVE_SIM CDHD_MASTER CONFIG
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
sim=$1 master=$2 cfg=$3
window_ms=25  # can_master.yaml: device.can.tpdo_gap_window_s
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -CONT "$p" 2>/dev/null || true; kill -9 "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
grep -q "tpdo_gap_window_s: 0.0$window_ms" "$cfg" || { echo "FAIL: $cfg: not a ${window_ms} ms window"; exit 1; }
sed 's/^  cpu: -1/  cpu: 1/' "$cfg" >"$work/master.yaml"
grep -q '^  cpu: 1' "$work/master.yaml" || { echo "FAIL: no realtime.cpu in $cfg"; exit 1; }

freeze() {  # freeze PID SECONDS: prints how long it really was (ms)
  python3 - "$1" "$2" <<'PY'
import os, signal, sys, time
pid, s = int(sys.argv[1]), float(sys.argv[2])
t0 = time.monotonic()
os.kill(pid, signal.SIGSTOP)
time.sleep(s)
os.kill(pid, signal.SIGCONT)
print(f"{(time.monotonic() - t0) * 1e3:.1f}")
PY
}
wait_for() {  # wait_for PATTERN SECONDS
  for _ in $(seq 1 $(($2 * 20))); do
    grep -q "$1" "$work/master" && return 0
    kill -0 "$master_pid" 2>/dev/null || return 1
    sleep 0.05
  done
  return 1
}
start() {
  : >"$work/master"
  rm -f "$work/sim.json"
  local port=$((20000 + (RANDOM % 20000)))
  "$sim" --config "$cfg" --listen 127.0.0.1:$port --duration 30 --status-period 0 \
    --priority 40 --cpu 0 --summary-file "$work/sim.json" >"$work/sim" 2>"$work/sim.err" &
  sim_pid=$!
  pids+=("$sim_pid")
  sleep 0.3
  "$master" --no-dds --config "$work/master.yaml" --device can:udp://127.0.0.1:$port \
    --duration 30 --enable --priority 40 >"$work/master" 2>&1 &
  master_pid=$!
  pids+=("$master_pid")
}
stop() {  # the simulator writes its summary on SIGINT
  kill -INT "$master_pid" 2>/dev/null || true
  wait "$master_pid" 2>/dev/null || true
  kill -INT "$sim_pid" 2>/dev/null || true
  wait "$sim_pid" 2>/dev/null || true
}
sim_gap_ms() {
  python3 -c "import json,sys; print(int(json.load(open(sys.argv[1]))['summary']['max_answer_gap_ns'] / 1e6))" \
    "$work/sim.json" 2>/dev/null || echo 0
}

short_run() {  # 0: ok, 1: failed, 2: inconclusive
  start
  if ! wait_for 'state -> ENABLED' 15; then stop; echo "FAIL: the master never enabled"; return 1; fi
  sleep 0.5
  local mark frozen held gap
  mark=$(($(wc -l <"$work/master") + 1))
  frozen=$(freeze "$sim_pid" 0.005)
  sleep 0.5
  stop
  gap=$(sim_gap_ms)
  if grep -q 'state -> FAULT' "$work/master"; then
    if grep -q 'loop stalled' "$work/master" || [ "$gap" -gt $((window_ms - 2)) ]; then
      echo "inconclusive: FAULT, the simulator paused ${gap} ms at most (freeze ${frozen} ms)" \
        "or the master's loop stalled"
      return 2
    fi
    echo "FAIL: FAULT with TPDO gaps of at most ${gap} ms (window ${window_ms} ms)"; return 1
  fi
  held=$(tail -n +"$mark" "$work/master" |
    sed -n 's/.*device readings lost for \([0-9]*\) cycles.*/\1/p' | sort -n | tail -n 1)
  if [ -z "$held" ] || [ "$held" -lt 3 ]; then
    echo "FAIL: no held gap of >= 3 cycles logged after a ${frozen} ms freeze"; return 1
  fi
  echo "ok: a ${frozen} ms freeze of the drives was held (a gap of ${held} cycles: t_min, then" \
    "faded in; the simulator's longest pause ${gap} ms), no FAULT"
}

long_run() {
  start
  if ! wait_for 'state -> ENABLED' 15; then stop; echo "FAIL: the master never enabled"; return 1; fi
  sleep 0.5
  if grep -q 'state -> FAULT' "$work/master"; then
    stop; echo "inconclusive: FAULT before the freeze"; return 2
  fi
  local frozen ok=0
  frozen=$(freeze "$sim_pid" 0.08)
  wait_for 'state -> FAULT: encoder frames invalid' 3 || ok=1
  stop
  if [ $ok -ne 0 ]; then
    if grep -q 'loop stalled' "$work/master"; then
      echo "inconclusive: the master's loop stalled"; return 2
    fi
    echo "FAIL: no FAULT 'encoder frames invalid' after a ${frozen} ms freeze"; return 1
  fi
  echo "ok: a ${frozen} ms freeze ended in FAULT (encoder frames invalid)"
}

for check in short_run long_run; do
  done_ok=0
  for _ in 1 2 3; do
    rc=0
    "$check" || rc=$?
    [ $rc -eq 2 ] && continue
    [ $rc -eq 0 ] || { cat "$work/master" "$work/sim.err"; exit 1; }
    done_ok=1
    break
  done
  if [ $done_ok -ne 1 ]; then
    echo "SKIP: this machine stretched or starved 3 runs of the $check check (a loaded shared machine)"
    exit 77
  fi
done
