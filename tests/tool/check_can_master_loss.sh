#!/usr/bin/env bash
# The drives react on their own when the master dies or freezes (CiA 301 heartbeat consumer):
# cdhd-master drives cdhd-drive-sim over CAN-over-UDP; once the eight drives are in operation
# enabled the master is killed (SIGKILL) or frozen (SIGSTOP). Every drive must detect the lost
# heartbeat within the consumer time and end powered off (quick stop, hold t_min for the hold
# time, then off), read from the simulator's JSON summary. Bounds: the configured times plus a
# slack for this loaded machine (the simulator's own loop may be late; it never runs early).
# Usage: check_can_master_loss.sh CDHD_DRIVE_SIM CDHD_MASTER CONFIG
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
sim=$1 master=$2 cfg=$3
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -CONT "$p" 2>/dev/null || true; kill -9 "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT

run() {
  local mode=$1
  local port=$((20000 + (RANDOM % 20000)))
  "$sim" --config "$cfg" --listen 127.0.0.1:$port --duration 25 --status-period 0.05 \
    --exit-after-reaction --summary-file "$work/$mode.json" >"$work/$mode.sim" 2>"$work/$mode.sim.err" &
  local sim_pid=$!
  pids+=("$sim_pid")
  sleep 0.3
  "$master" --no-dds --config "$cfg" --device can:udp://127.0.0.1:$port --duration 60 \
    >"$work/$mode.master" 2>&1 &
  local master_pid=$!
  pids+=("$master_pid")
  # Wait for the eight drives in operation enabled.
  local ok=0
  for _ in $(seq 1 300); do
    if [ "$(tail -n 1 "$work/$mode.sim" 2>/dev/null | grep -o '"state":"operation enabled"' | wc -l)" -eq 8 ]; then
      ok=1; break
    fi
    sleep 0.05
  done
  if [ $ok -ne 1 ]; then
    echo "FAIL ($mode): the drives never reached operation enabled"
    tail -n 3 "$work/$mode.sim"; cat "$work/$mode.sim.err" "$work/$mode.master"; exit 1
  fi
  if [ "$mode" = kill ]; then kill -9 "$master_pid"; else kill -STOP "$master_pid"; fi
  for _ in $(seq 1 200); do
    kill -0 "$sim_pid" 2>/dev/null || break
    sleep 0.05
  done
  if kill -0 "$sim_pid" 2>/dev/null; then
    echo "FAIL ($mode): the drives did not all react within 10 s"; tail -n 2 "$work/$mode.sim"; exit 1
  fi
  wait "$sim_pid" || { echo "FAIL ($mode): cdhd-drive-sim failed"; cat "$work/$mode.sim.err"; exit 1; }
  kill -CONT "$master_pid" 2>/dev/null || true
  kill -9 "$master_pid" 2>/dev/null || true
  python3 - "$work/$mode.json" "$mode" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
mode = sys.argv[2]
consumer, hold, slack = 0.100, 0.5, 0.5   # can_master.yaml: drive_consumer_timeout_s, fault_hold_s
assert s["reacted"], f"{mode}: not every drive reacted"
worst_detect = worst_off = 0.0
for d in s["summary"]["drives"]:
    n = d["node"]
    assert d["heartbeat_lost"], f"{mode}: node {n} did not notice the lost heartbeat"
    detect = (d["heartbeat_lost_ns"] - d["last_master_heartbeat_ns"]) * 1e-9
    assert consumer < detect <= consumer + slack, f"{mode}: node {n} detected after {detect:.3f} s"
    assert d["state"] == "fault" and d["target_torque"] == 0, f"{mode}: node {n} still powered: {d}"
    if d["power_off_ns"]:
        off = (d["power_off_ns"] - d["heartbeat_lost_ns"]) * 1e-9
        if d["reaction_hold"]:
            assert hold <= off <= hold + slack, f"{mode}: node {n} held {off:.3f} s"
        worst_off = max(worst_off, off)
    worst_detect = max(worst_detect, detect)
print(f"ok ({mode}): 8 drives lost the master heartbeat after <= {worst_detect*1e3:.1f} ms "
      f"(consumer {consumer*1e3:.0f} ms) and powered off <= {worst_off*1e3:.1f} ms later")
PY
}

run kill
run stop
