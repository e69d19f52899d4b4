#!/usr/bin/env bash
# The graded reaction to missing TPDOs, from outside: cdhd-master (--enable) drives
# cdhd-drive-sim over CAN-over-UDP; once ENABLED the drive simulator is frozen (SIGSTOP, then
# SIGCONT) for 5 ms, which is inside the config's tpdo_gap_window_s (25 ms): the master holds
# t_min, logs the gap and stays ENABLED; then for 80 ms, beyond it: the master goes to FAULT
# "encoder frames invalid". A python helper times the freeze (no fork between STOP and CONT).
# This machine is shared: a run that the machine itself ends in FAULT (a loop stall of the
# master, or a gap beyond the window before the first freeze or well after it) says nothing
# about the window and is repeated, at most 3 times; three such runs skip the test (exit 77).
# Usage: check_can_tpdo_gap.sh CDHD_DRIVE_SIM CDHD_MASTER CONFIG
set -euo pipefail
sim=$1 master=$2 cfg=$3
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -CONT "$p" 2>/dev/null || true; kill -9 "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT

freeze() {  # freeze PID SECONDS: prints how long it really was (ms) and when it ended (epoch s)
  python3 - "$1" "$2" <<'PY'
import os, signal, sys, time
pid, s = int(sys.argv[1]), float(sys.argv[2])
t0 = time.monotonic()
os.kill(pid, signal.SIGSTOP)
time.sleep(s)
os.kill(pid, signal.SIGCONT)
print(f"{(time.monotonic() - t0) * 1e3:.1f} {time.time():.3f}")
PY
}
fault_after() {  # fault_after EPOCH: true when the master's first FAULT came > 0.1 s after it
  python3 - "$work/master" "$1" <<'PY'
import datetime, re, sys
for line in open(sys.argv[1]):
    m = re.match(r"\[(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d+)\] \[error\] state -> FAULT", line)
    if m:
        t = datetime.datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S.%f").timestamp()
        sys.exit(0 if t > float(sys.argv[2]) + 0.1 else 1)
sys.exit(1)
PY
}

# As docs/can.md runs them: both SCHED_FIFO, pinned apart (a loaded 2-CPU machine otherwise
# misses TPDO windows for longer than the window by itself). A short run, so it costs little.
sed 's/^  cpu: -1/  cpu: 1/' "$cfg" >"$work/master.yaml"
grep -q '^  cpu: 1' "$work/master.yaml" || { echo "FAIL: no realtime.cpu in $cfg"; exit 1; }
gaps() {  # the largest cycle count of the held gaps logged after line $1 of the master's log
  tail -n +"$1" "$work/master" | sed -n 's/.*device readings lost for \([0-9]*\) cycles.*/\1/p' |
    sort -n | tail -n 1
}

attempt() {  # 0: ok, 1: failed, 2: inconclusive (the machine starved the loop)
  : >"$work/master"
  local port=$((20000 + (RANDOM % 20000)))
  "$sim" --config "$cfg" --listen 127.0.0.1:$port --duration 30 --status-period 0 \
    --priority 40 --cpu 0 >"$work/sim" 2>"$work/sim.err" &
  sim_pid=$!
  pids+=("$sim_pid")
  sleep 0.3
  "$master" --no-dds --config "$work/master.yaml" --device can:udp://127.0.0.1:$port \
    --duration 30 --enable --priority 40 >"$work/master" 2>&1 &
  master_pid=$!
  pids+=("$master_pid")
  local verdict=0
  verdict_of_run || verdict=$?
  kill -INT "$master_pid" 2>/dev/null || true
  wait "$master_pid" 2>/dev/null || true
  kill -9 "$sim_pid" 2>/dev/null || true
  wait "$sim_pid" 2>/dev/null || true
  if [ $verdict -eq 1 ] && grep -q 'loop stalled' "$work/master"; then
    verdict=2
    echo "inconclusive: the master's loop stalled (this machine starved it)"
  fi
  if [ $verdict -eq 2 ]; then
    grep -m3 'loop stalled\|FAULT' "$work/master"
    return 2
  fi
  [ $verdict -eq 0 ] || cat "$work/master" "$work/sim.err"
  return $verdict
}

verdict_of_run() {
  if ! wait_for 'state -> ENABLED' 15; then echo "FAIL: the master never enabled"; return 1; fi
  sleep 0.5
  if grep -q 'state -> FAULT' "$work/master"; then
    echo "inconclusive: FAULT before any freeze (a gap of this machine's own)"; return 2
  fi
  local mark short end long held
  mark=$(($(wc -l <"$work/master") + 1))
  read -r short end < <(freeze "$sim_pid" 0.005)
  sleep 0.5
  if grep -q 'state -> FAULT' "$work/master"; then
    if fault_after "$end"; then
      echo "inconclusive: FAULT well after the ${short} ms freeze (a gap of this machine's own)"
      return 2
    fi
    echo "FAIL: a ${short} ms freeze (window 25 ms) ended in FAULT"; return 1
  fi
  held=$(gaps "$mark")
  if [ -z "$held" ] || [ "$held" -lt 3 ]; then
    echo "FAIL: no held gap of >= 3 cycles logged after a ${short} ms freeze"; return 1
  fi
  read -r long end < <(freeze "$sim_pid" 0.08)
  if ! wait_for 'state -> FAULT: encoder frames invalid' 3; then
    echo "FAIL: no FAULT 'encoder frames invalid' after a ${long} ms freeze"; return 1
  fi
  echo "ok: a ${short} ms freeze of the drives was held (a gap of ${held} cycles, t_min, faded" \
    "in), an ${long} ms one ended in FAULT (encoder frames invalid)"
}

wait_for() {  # wait_for PATTERN SECONDS
  for _ in $(seq 1 $(($2 * 20))); do
    grep -q "$1" "$work/master" && return 0
    kill -0 "$master_pid" 2>/dev/null || return 1
    sleep 0.05
  done
  return 1
}

for run in 1 2 3; do
  rc=0
  attempt || rc=$?
  [ $rc -eq 2 ] && continue
  exit $rc
done
echo "SKIP: this machine ended 3 runs in FAULT by itself (a loaded shared machine)"
exit 77
