#!/usr/bin/env bash
# `cdhd topic` and `cdhd state` (run by `cdhd` as the sibling cdhd-topic) against a real
# cdhd-master --device sim and cdhd-echo on loopback DDS, with a device name and domain of
# this run's own (docs/tools.md). Every wait is a generous bound; nothing asserts a rate.
#
#   check_topic_tools.sh BUILD_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
. "$(dirname "$0")/dds_session_lib.sh"
cdhd=$BUILD/device/cdhd
py=/usr/bin/python3
profile=cdhd.participant.loopback
domain=$((100 + $$ % 50))
dev=topics$$
WORK=$(mktemp -d)
cleanup() {
  kill -KILL ${ECHO_PID:-} ${MASTER_PID:-} 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$WORK"/*.log; do echo "--- $f"; tail -n 20 "$f"; done
  exit 1
}
dds=(--profile "$profile" --domain "$domain")
# Runs `cdhd ARGS...` with a time limit; sets RC and OUT (stdout), stderr in $WORK/err.log.
run() {
  RC=0
  OUT=$(timeout 60 "$cdhd" "$@" 2>"$WORK/err.log") || RC=$?
}

"$BUILD/device/cdhd-topic" --version | grep -Eq '^cdhd-topic [0-9]+\.[0-9]+\.[0-9]+$' || fail "--version"
"$cdhd" --help | grep -q "topic" || fail "cdhd --help does not list topic"
run topic echo --help
[ "$RC" = 0 ] && grep -q -- "--count" <<<"$OUT" || fail "cdhd topic echo --help: $OUT"

start_master "$WORK/master.log" "$profile" "$domain" "$dev" 90 --priority 0
start_echo "$WORK/echo.log" "$profile" "$domain" "$dev"
wait_line "$WORK/echo.log" "receiving: first pose" 20 >/dev/null || fail "the echo got no pose within 20 s"

# list: the device's five topics, with writers.
run topic list --json --wait 4 "${dds[@]}"
[ "$RC" = 0 ] || fail "topic list: exit $RC"
for t in measured_cp servo_cf status operating_state state_command; do
  grep -q "\"topic\":\"$dev/$t\"" <<<"$OUT" || fail "topic list lacks $dev/$t: $OUT"
done
grep "\"topic\":\"$dev/measured_cp\"" <<<"$OUT" | grep -q '"type":"cdhd::PoseGrasp"' || fail "type of measured_cp: $OUT"

# echo: valid JSON samples with units, seq increasing.
run topic echo "$dev/measured_cp" --count 5 "${dds[@]}"
[ "$RC" = 0 ] || fail "topic echo: exit $RC $(cat "$WORK/err.log")"
"$py" -c '
import json, sys
lines = [json.loads(l) for l in sys.stdin.read().splitlines()]
assert len(lines) == 5, len(lines)
seqs = [l["seq"] for l in lines]
assert seqs == sorted(seqs) and len(set(seqs)) == 5, seqs
for l in lines:
    assert len(l["position_m"]) == 3 and len(l["orientation_wxyz"]) == 4, l
    assert abs(sum(q * q for q in l["orientation_wxyz"]) - 1) < 1e-6, l
    assert all(abs(x) < 1.0 for x in l["position_m"]), l   # metres: inside a 1 m frame
' <<<"$OUT" || fail "topic echo output: $OUT"
run topic echo "$dev/operating_state" --count 1 "${dds[@]}"
grep -Eq '"state":"(ENABLED|DISABLED|PAUSED|FAULT)"' <<<"$OUT" || fail "operating_state: $OUT"

# hz: a positive rate on the pose stream, the totals with the version.
run topic hz "$dev/measured_cp" --duration 2 --window 1 "${dds[@]}"
[ "$RC" = 0 ] || fail "topic hz: exit $RC"
tail -1 <<<"$OUT" | "$py" -c '
import json, sys
d = json.loads(sys.stdin.read())
assert d["samples"] > 0 and d["rate_hz"] > 0 and d["gaps"] >= 0 and d["lost"] >= 0, d
assert d["version"].count(".") == 2, d
' || fail "topic hz output: $OUT"

# info: the echo's force writer and the master's reader match (light on both ends) ...
run topic info "$dev/servo_cf" "${dds[@]}"
[ "$RC" = 0 ] || fail "topic info servo_cf: exit $RC: $OUT"
"$py" -c '
import json, sys
d = json.load(sys.stdin)
assert any(w["participant"].startswith("cdhd-echo") for w in d["writers"]), d["writers"]
assert any(r["participant"] == "cdhd-master" for r in d["readers"]), d["readers"]
assert d["status"] == "ok" and d["probe"]["matched_writers"] >= 1, d
' <<<"$OUT" || fail "topic info servo_cf: $OUT"
# ... a spec-profile reader does not match the light writer, and says which policies.
run topic info "$dev/servo_cf" --reader-profile cdhd.stream.reader "${dds[@]}"
[ "$RC" = 1 ] || fail "info with the spec reader: exit $RC, expected 1: $OUT"
grep -Eq 'incompatible (DEADLINE|LIVELINESS)' <<<"$OUT" || fail "no policy named: $OUT"
# A device name nobody uses: no writer, and the topic that is written is named.
run topic info "nobody$$/measured_cp" --wait 1 "${dds[@]}"
[ "$RC" = 1 ] && grep -q "no writer on 'nobody$$/measured_cp'" <<<"$OUT" &&
  grep -q "$dev/measured_cp" <<<"$OUT" || fail "info without writer: exit $RC: $OUT"
run topic echo "nobody$$/measured_cp" --wait 1 "${dds[@]}"
[ "$RC" = 1 ] && grep -q "no writer" "$WORK/err.log" || fail "echo without writer: exit $RC"

# state: disable is confirmed, resume while disabled refused (exit 5, the rule named),
# enable confirmed again; a device with no master times out (exit 3).
# An overloaded machine can drive the simulated master into FAULT (its drives time out):
# then clear it first; if it cannot be cleared, every command but clear-fault is refused with
# the fault named, which is checked instead.
run state clear-fault --device-name "$dev" --timeout 10 "${dds[@]}"
[ "$RC" = 0 ] || [ "$RC" = 5 ] || fail "state clear-fault: exit $RC: $OUT $(cat "$WORK/err.log")"
run state disable --device-name "$dev" --timeout 10 "${dds[@]}"
if [ "$RC" = 5 ] && grep -q '"state":"FAULT"' <<<"$OUT"; then
  echo "note: the master stayed in FAULT on this machine: $OUT"
  run state resume --device-name "$dev" --timeout 10 "${dds[@]}"
  [ "$RC" = 5 ] && grep -q "clear-fault first" <<<"$OUT" || fail "resume in FAULT: exit $RC: $OUT"
else
  [ "$RC" = 0 ] && grep -q '"result":"confirmed"' <<<"$OUT" && grep -q '"state":"DISABLED"' <<<"$OUT" ||
    fail "state disable: exit $RC: $OUT $(cat "$WORK/err.log")"
  run state resume --device-name "$dev" --timeout 10 "${dds[@]}"
  [ "$RC" = 5 ] && grep -q '"result":"refused"' <<<"$OUT" && grep -q "resume needs PAUSED" <<<"$OUT" ||
    fail "state resume while disabled: exit $RC: $OUT"
  run state enable --device-name "$dev" --timeout 10 "${dds[@]}"
  # Enable can be refused when the machine faults the master meanwhile; then FAULT is named.
  { [ "$RC" = 0 ] && grep -q '"state":"ENABLED"' <<<"$OUT"; } ||
    { [ "$RC" = 5 ] && grep -q '"state":"FAULT"' <<<"$OUT"; } || fail "state enable: exit $RC: $OUT"
fi
run state pause --device-name "nobody$$" --timeout 1 "${dds[@]}"
[ "$RC" = 3 ] && grep -q "no master" "$WORK/err.log" || fail "state without master: exit $RC"
run state bogus --device-name "$dev"
[ "$RC" != 0 ] || fail "an unknown state command was accepted"

kill -TERM "$ECHO_PID" "$MASTER_PID"
wait_exit "$MASTER_PID" 20
echo "ok: topic list/echo/hz/info and state against $dev on domain $domain"
