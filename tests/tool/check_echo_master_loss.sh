#!/bin/bash
# A force source notices a killed master and stops commanding: cdhd-echo (hold 50 ms)
# answers cdhd-master, the master is killed (SIGKILL); the echo must log the silence within
# BOUND_S and write no servo_cf after it (its final count of answers equals the count it
# logged at the silence); a new master brings it back ("receiving again").
#
#   check_echo_master_loss.sh BUILD_DIR [PROFILE]   (default: cdhd.participant.loopback)
#
# Environment: CDHD_LOSS_BOUND_S (0.5), CDHD_LOSS_DOMAIN (75).
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
profile=${2:-cdhd.participant.loopback}
. "$(dirname "$0")/dds_session_lib.sh"
bound=${CDHD_LOSS_BOUND_S:-0.5}
domain=${CDHD_LOSS_DOMAIN:-75}
WORK=$(mktemp -d)
cleanup() {
  kill -KILL ${ECHO_PID:-} ${MASTER_PID:-} 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  echo "--- echo log"; cat "$WORK/echo.log"
  exit 1
}
device=loss$$
start_echo "$WORK/echo.log" "$profile" "$domain" "$device" --hold 0.05
start_master "$WORK/master1.log" "$profile" "$domain" "$device" 30
wait_line "$WORK/echo.log" "receiving: first pose" 5 >/dev/null || fail "no pose within 5 s"
sleep 1
lines=$(wc -l <"$WORK/echo.log")
t0=$(now_s)
kill -KILL "$MASTER_PID"
wait "$MASTER_PID" 2>/dev/null
line=$(wait_line "$WORK/echo.log" "silent for .* stopped commanding" 2 "$lines") ||
  fail "the echo did not report the lost master within 2 s"
noticed=$(echo "$(line_time "$line") - $t0" | bc)
noticed=$(echo "if ($noticed < 0) 0 else $noticed" | bc)
at_loss=$(echo "$line" | sed -n 's/.*answered \([0-9]*\) so far.*/\1/p')
printf 'echo reported the killed master after %.3f s (bound %s s), answered %s by then\n' \
  "$noticed" "$bound" "$at_loss"
[ "$(echo "$noticed > $bound" | bc)" = 0 ] || fail "noticed after $noticed s > $bound s"
sleep 1
# Nothing written while the master is gone: a second master brings the poses back.
start_master "$WORK/master2.log" "$profile" "$domain" "$device" 30
wait_line "$WORK/echo.log" "receiving again after" 5 "$lines" >/dev/null ||
  fail "the echo did not resume with a new master"
kill -KILL "$MASTER_PID"
wait "$MASTER_PID" 2>/dev/null
wait_line "$WORK/echo.log" "silent for .* stopped commanding" 2 "$((lines + 2))" >/dev/null ||
  fail "the second loss was not reported"
last=$(grep "stopped commanding" "$WORK/echo.log" | tail -1 | sed -n 's/.*answered \([0-9]*\) so far.*/\1/p')
sleep 0.5
kill -TERM "$ECHO_PID"
wait_exit "$ECHO_PID" 10
[ "$EXIT_RC" = 0 ] || fail "cdhd-echo exited with $EXIT_RC"
final=$(grep "answered" "$WORK/echo.log" | tail -1 | sed -n 's/.*answered \([0-9]*\), failed.*/\1/p')
echo "answered at the second loss: $last; at exit: $final"
[ -n "$final" ] && [ "$final" = "$last" ] || fail "servo_cf written after the master was lost"
[ "$at_loss" -gt 0 ] || fail "no answers before the loss"
echo ok
