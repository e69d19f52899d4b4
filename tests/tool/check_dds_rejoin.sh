#!/bin/bash
# A force source frozen beyond the participant lease comes back on its own: cdhd-master
# (simulated device) and cdhd-echo run on a profiles file whose participant lease is LEASE_S
# (2 s: a copy of the shipped XML made for the test, to keep it short). PEERS more
# participants (cdhd-echo on other devices) join LEAD_S before the echo is stopped with
# SIGSTOP for FREEZE_S (lease + 2 s): the master drops the echo's participant, and the echo
# still owes a newcomer its endpoint announcements. On SIGCONT Fast DDS 2.9.1 re-learns the
# echo's endpoints at the master only through one initial ACKNACK, which the echo's SEDP
# heartbeat (to every reader, because of the newcomer) can pre-empt (docs/dds.md, "A freeze
# beyond the lease"): with the build before the re-join the master never heard the echo again
# in 3 of 8 trials. The echo must see its own freeze and re-join the domain as a new
# participant; the master must pick the source up again ("active: fading in", stamped after
# the SIGCONT) within RECOVER_S; its summary must show the new writer (writer_restarts >= 1),
# the echo's summary a re-join.
#
#   check_dds_rejoin.sh BUILD_DIR SOURCE_DIR [PROFILE]
#
# Environment: CDHD_REJOIN_LEASE_S (2), CDHD_REJOIN_FREEZE_S (lease + 2),
# CDHD_REJOIN_RECOVER_S (10), CDHD_REJOIN_PEERS (3), CDHD_REJOIN_LEAD_S (0.5),
# CDHD_REJOIN_DOMAIN (57), CDHD_REJOIN_REQUIRE (1; 0: only say whether the master picked the
# source up again, exit 1 if not: for counting trials of an older build), CDHD_REJOIN_KEEP
# (keep the logs), CDHD_REJOIN_GDB (a failure attaches gdb to the echo: WORK/echo.gdb).
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
profile=${3:-cdhd.participant.loopback}
. "$(dirname "$0")/dds_session_lib.sh"
lease=${CDHD_REJOIN_LEASE_S:-2}
freeze=${CDHD_REJOIN_FREEZE_S:-$((lease + 2))}
recover=${CDHD_REJOIN_RECOVER_S:-10}
domain=${CDHD_REJOIN_DOMAIN:-57}
require=${CDHD_REJOIN_REQUIRE:-1}
peers=${CDHD_REJOIN_PEERS:-3}
lead=${CDHD_REJOIN_LEAD_S:-0.5}
WORK=$(mktemp -d)
master_pid= echo_pid=
cleanup() {
  for p in $echo_pid $master_pid ${peer_pids[@]+"${peer_pids[@]}"}; do
    kill -CONT "$p" 2>/dev/null
    kill -KILL "$p" 2>/dev/null
    wait "$p" 2>/dev/null
  done
  if [ -n "${CDHD_REJOIN_KEEP:-}" ]; then echo "kept $WORK"; else rm -rf "$WORK"; fi
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  if [ -n "${CDHD_REJOIN_GDB:-}" ] && [ -n "$echo_pid" ]; then
    gdb -p "$echo_pid" -batch -ex "thread apply all bt" >"$WORK/echo.gdb" 2>&1
  fi
  echo "--- master log (tail)"; tail -8 "$WORK/master.log"
  echo "--- echo log (tail)"; tail -8 "$WORK/echo.log"
  exit 1
}

# The shipped profiles with the participant lease shortened (every participant profile).
xml=$WORK/profiles.xml
sed "s|<leaseDuration><sec>[0-9]*</sec><nanosec>0</nanosec></leaseDuration>|<leaseDuration><sec>$lease</sec><nanosec>0</nanosec></leaseDuration>|" \
  "$SRC/deploy/dds/cdhd_profiles.xml" >"$xml"
n=$(grep -c "<leaseDuration><sec>$lease</sec>" "$xml")
[ "$n" -gt 0 ] || fail "no participant lease found to shorten in deploy/dds/cdhd_profiles.xml"

device=rejoin$$
start=$(now_s)
start_master "$WORK/master.log" "$profile" "$domain" "$device" 60 --profiles-file "$xml" \
  --summary-file "$WORK/master.json"
master_pid=$MASTER_PID
echo_args=()
[ "$require" = 1 ] && echo_args=(--summary-file "$WORK/echo.json")
start_echo "$WORK/echo.log" "$profile" "$domain" "$device" --profiles-file "$xml" \
  --duration 60 "${echo_args[@]}"
echo_pid=$ECHO_PID
wait_line "$WORK/master.log" "force source .* active: fading in" 10 >/dev/null ||
  fail "the master never picked the echo up at the start"
# Other participants on the domain (cdhd-echo on other devices: any peer will do), each of
# which re-discovers the echo after the freeze: the echo re-sending its endpoints to one of
# them makes its SEDP writers heartbeat every reader, and that heartbeat can reach the master
# before the master's initial ACKNACK (docs/dds.md): the race needs more than one peer.
peer_pids=()
for i in $(seq 1 "$peers"); do
  "$(echo_bin)" --profile "$profile" --domain "$domain" --device-name "peer${i}_$$" \
    --profiles-file "$xml" --duration 60 >"$WORK/peer$i.log" 2>&1 &
  peer_pids+=($!)
done
sleep "$lead"

kill -STOP "$echo_pid"
sleep "$freeze"
continued=$(now_s)
kill -CONT "$echo_pid"
# The master's first "active" line stamped after the SIGCONT.
picked=
deadline=$(echo "$continued + $recover" | bc)
while [ -z "$picked" ]; do
  while read -r line; do
    t=$(line_time "$line")
    if [ "$(echo "$t >= $continued" | bc)" = 1 ]; then
      picked=$(echo "$t - $continued" | bc)
      break
    fi
  done < <(grep -E -- "force source .* active: fading in" "$WORK/master.log")
  [ -n "$picked" ] || [ "$(echo "$(now_s) > $deadline" | bc)" = 0 ] || break
  [ -n "$picked" ] || sleep 0.05
done
if [ -n "$picked" ]; then
  printf 'picked up again %.2f s after SIGCONT (frozen %s s, lease %s s)\n' "$picked" "$freeze" "$lease"
else
  echo "not picked up again within $recover s after SIGCONT (frozen $freeze s, lease $lease s)"
  [ "$require" = 1 ] || exit 1
  fail "the master did not pick the frozen source up again within $recover s"
fi
[ "$require" = 1 ] || exit 0
rejoin=$(grep -m1 "re-joined the domain as a new participant" "$WORK/echo.log") ||
  fail "the echo did not log its re-join"
echo "echo: ${rejoin#*] }"

kill -TERM "$echo_pid"
wait_exit "$echo_pid" 10
[ "$EXIT_RC" = 0 ] || fail "cdhd-echo exited with $EXIT_RC"
echo_pid=
kill -TERM "$master_pid"
wait_exit "$master_pid" 10
# 4: a budget of the run missed (the loaded machine's timing), not this test's concern.
[ "$EXIT_RC" = 0 ] || [ "$EXIT_RC" = 4 ] || fail "cdhd-master exited with $EXIT_RC"
master_pid=
python3 - "$WORK/master.json" "$WORK/echo.json" <<'EOF' || fail "summaries"
import json, sys
master = json.load(open(sys.argv[1]))
echo = json.load(open(sys.argv[2]))
src = master["sources"][0]
assert src["writer_restarts"] >= 1, f"master: the echo's new writer never delivered: {src}"
assert src["accepted"] > 0, src
# One re-join per freeze (a machine that starves the echo beyond the threshold adds one).
assert echo["rejoins"] >= 1, f"echo: rejoins {echo['rejoins']}, expected at least 1"
assert echo["answered"] > 0, echo
print(f"master: source '{src['name']}' accepted {src['accepted']}, writer restarts "
      f"{src['writer_restarts']}; echo: rejoins {echo['rejoins']}, answered {echo['answered']}")
EOF
printf 'ok: total %.1f s\n' "$(echo "$(now_s) - $start" | bc)"
