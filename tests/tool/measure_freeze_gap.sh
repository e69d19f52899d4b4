#!/bin/bash
# The status gap that a frozen peer causes at another, running process (docs/dds.md,
# "Transports: no shared memory by default"): cdhd-master (simulated device, enabled) and
# cdhd-echo on PROFILE, `cdhd-topic topic hz <dev>/status` beside them; the echo is frozen
# (SIGSTOP) from 4 s to 8 s. Per run it prints the largest status interval during the
# freeze and outside it, and the status samples lost by sequence. A measurement, not a
# test: it judges nothing.
#
#   measure_freeze_gap.sh BUILD_DIR PROFILE [RUNS]     e.g. build cdhd.participant.loopback.shm 8
set -u
BUILD=$1
PROFILE=$2
RUNS=${3:-1}
device=gap$$
WORK=$(mktemp -d)
trap 'kill -KILL ${MASTER_PID:-} ${ECHO_PID:-} ${HZ_PID:-} 2>/dev/null; rm -rf "$WORK"' EXIT
for run in $(seq 1 "$RUNS"); do
  domain=$((200 + ($$ + run) % 30))
  common=(--profile "$PROFILE" --domain "$domain")
  "$BUILD/master/cdhd-master" --device sim --enable --duration 13 --device-name "$device" \
    --log-level warn "${common[@]}" >"$WORK/master.log" 2>&1 &
  MASTER_PID=$!
  sleep 0.5
  "$BUILD/remote/cdhd-echo" --device-name "$device" --duration 12 --log-level warn "${common[@]}" \
    >"$WORK/echo.log" 2>&1 &
  ECHO_PID=$!
  "$BUILD/device/cdhd-topic" topic hz "$device/status" --window 1 --duration 11 "${common[@]}" \
    >"$WORK/hz.log" 2>&1 &
  HZ_PID=$!
  sleep 4
  kill -STOP "$ECHO_PID"
  sleep 4
  kill -CONT "$ECHO_PID"
  wait "$HZ_PID" "$ECHO_PID" "$MASTER_PID"
  # Windows of 1 s from the reader's start (about 0.5 s after the master's): 4 to 8 hold the
  # freeze.
  python3 - "$WORK/hz.log" "$run" "$PROFILE" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
windows = [r["max_interval_ms"] for r in rows if "duration_s" not in r]
if len(windows) < 9:
    print(f"run {sys.argv[2]} {sys.argv[3]}: only {len(windows)} windows (no status?)")
    sys.exit(0)
print(f"run {sys.argv[2]} {sys.argv[3]}: largest status interval {max(windows[3:8]):.0f} ms "
      f"during the freeze, {max(windows[:3] + windows[8:]):.0f} ms outside it; "
      f"lost by sequence {rows[-1]['lost']}")
PY
done
