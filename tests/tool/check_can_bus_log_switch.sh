#!/usr/bin/env bash
# The CAN bus log switched at run time from the master (docs/can.md): cdhd-master drives
# cdhd-drive-sim with device.can.bus_log set and bus_log_enabled false. The file stays empty
# until SIGUSR1 switches the log on; then candump -l lines appear (SYNC, the eight TPDOs,
# the master's heartbeat); a second SIGUSR1 switches it off and no line is added any more; a third
# switches it on again.
# Usage: check_can_bus_log_switch.sh CDHD_DRIVE_SIM CDHD_MASTER CONFIG
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
sim=$1 master=$2 cfg=$3
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  echo "--- master:"; tail -n 20 "$work/master.out" || true
  echo "--- sim:"; tail -n 5 "$work/sim.err" || true
  exit 1
}
lines() { if [ -f "$log" ]; then wc -l <"$log"; else echo 0; fi; }
# Waits (at most 10 s) until the master's output has $1.
wait_master_says() {
  for _ in $(seq 1 200); do
    grep -q "$1" "$work/master.out" && return 0
    sleep 0.05
  done
  fail "the master never logged '$1'"
}

log=$work/bus.log
sed -e "s|^    bus_log: .*|    bus_log: \"$log\"|" \
    -e "s|^    bus_log_enabled: .*|    bus_log_enabled: false|" "$cfg" >"$work/master.yaml"
grep -q "bus_log: \"$log\"" "$work/master.yaml" || fail "could not set bus_log in $cfg"
grep -q "bus_log_enabled: false" "$work/master.yaml" || fail "could not set bus_log_enabled in $cfg"

port=$((20000 + (RANDOM % 20000)))
"$sim" --config "$work/master.yaml" --listen 127.0.0.1:$port --duration 60 --status-period 0.05 \
  >"$work/sim.out" 2>"$work/sim.err" &
sim_pid=$!
pids+=("$sim_pid")
sleep 0.3
"$master" --no-dds --config "$work/master.yaml" --device can:udp://127.0.0.1:$port --duration 60 \
  >"$work/master.out" 2>&1 &
master_pid=$!
pids+=("$master_pid")
ok=0
for _ in $(seq 1 300); do
  if [ "$(tail -n 1 "$work/sim.out" 2>/dev/null | grep -o '"state":"operation enabled"' | wc -l)" -eq 8 ]; then
    ok=1; break
  fi
  sleep 0.05
done
[ $ok -eq 1 ] || fail "the drives never reached operation enabled"
[ -f "$log" ] || fail "the bus log file was not created at configure"
sleep 0.2
[ "$(lines)" -eq 0 ] || fail "the log is off but has $(lines) lines"

kill -USR1 "$master_pid"
wait_master_says "CAN bus log on"
for _ in $(seq 1 200); do [ "$(lines)" -ge 500 ] && break; sleep 0.05; done
[ "$(lines)" -ge 500 ] || fail "only $(lines) lines 10 s after switching the log on"
python3 - "$log" <<'PY' || fail "the log is not in candump -l format"
import re, sys, time
text = open(sys.argv[1]).read()
lines = text.split("\n")[:-1]  # the last one may be incomplete while the writer runs
line = re.compile(r"^\((\d+)\.(\d{6})\) udp0 ([0-9A-F]{3}|[0-9A-F]{8})#(R|(?:[0-9A-F]{2}){0,8})$")
ids = set()
now = time.time()
for l in lines:
    m = line.match(l)
    assert m, f"not a candump -l line: {l!r}"
    assert abs(float(m.group(1) + "." + m.group(2)) - now) < 120, f"stamp not wall clock: {l!r}"
    ids.add(m.group(3))
assert "080" in ids, "no SYNC"
for n in range(1, 9):  # TPDOs answer every SYNC (RPDOs only while the loop powers the drives)
    assert f"18{n}" in ids, f"no TPDO1 of node {n}"
assert "764" in ids, "no master heartbeat (node 100)"
sync = [l for l in lines if " udp0 080#" in l]
assert all(l.endswith("080#") for l in sync), "SYNC carries no data"
print(f"ok: {len(lines)} candump -l lines, {len(ids)} identifiers")
PY

kill -USR1 "$master_pid"
wait_master_says "CAN bus log off"
sleep 0.3  # the writer empties its queue (every 5 ms)
n1=$(lines)
sleep 1.0
n2=$(lines)
[ "$n1" -eq "$n2" ] || fail "the log grew from $n1 to $n2 lines after switching it off"
kill -0 "$master_pid" 2>/dev/null || fail "the master died"

kill -USR1 "$master_pid"
for _ in $(seq 1 200); do [ "$(lines)" -gt "$((n2 + 100))" ] && break; sleep 0.05; done
[ "$(lines)" -gt "$((n2 + 100))" ] || fail "no new lines after switching the log on again"
[ "$(grep -c "CAN bus log on" "$work/master.out")" -eq 2 ] || fail "the second switch-on was not logged"
kill -TERM "$master_pid"
wait "$master_pid" || fail "cdhd-master did not end cleanly"
kill -TERM "$sim_pid" 2>/dev/null || true
wait "$sim_pid" 2>/dev/null || true
echo "ok: off ($n1 = $n2 lines for 1 s), on again ($(lines) lines)"
