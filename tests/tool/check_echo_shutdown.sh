#!/bin/bash
# cdhd-echo must exit 0 however its run ends: it is started and stopped RUNS times against a
# running cdhd-master (simulated device, 1 kHz poses), ended in turn by --duration, SIGTERM
# and SIGINT at varying moments, every second run with the master frozen (SIGSTOP) just
# before the end. The echo runs with a 0.1 ms hold: its watchdog reports a silence between
# almost every pose, so its events and the answers run during every shutdown (a shutdown
# that destroyed the reader before joining the watchdog crashed with SIGSEGV: 9 of 30 runs).
#
#   check_echo_shutdown.sh BUILD_DIR [PROFILE]
#
# Environment: CDHD_SHUTDOWN_RUNS (9), CDHD_SHUTDOWN_DOMAIN (76).
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
profile=${2:-cdhd.participant.loopback.udp}
. "$(dirname "$0")/dds_session_lib.sh"
runs=${CDHD_SHUTDOWN_RUNS:-9}
domain=${CDHD_SHUTDOWN_DOMAIN:-76}
WORK=$(mktemp -d)
master_pid=
cleanup() {
  if [ -n "$master_pid" ]; then
    kill -CONT "$master_pid" 2>/dev/null
    kill -TERM "$master_pid" 2>/dev/null
    wait "$master_pid" 2>/dev/null
  fi
  rm -rf "$WORK"
}
trap cleanup EXIT
device=shutdown$$
start=$(now_s)
start_master "$WORK/master.log" "$profile" "$domain" "$device" 600
master_pid=$MASTER_PID
fail=0
ends=(duration TERM INT)
for i in $(seq 1 "$runs"); do
  end=${ends[$(((i - 1) % 3))]}
  life=$(echo "0.4 + ($RANDOM % 40) / 100" | bc -l)  # 0.4 .. 0.8 s after the first pose
  log=$WORK/echo_$i.log
  if [ "$end" = duration ]; then
    start_echo "$log" "$profile" "$domain" "$device" --hold 0.0001 --duration 1.2
  else
    start_echo "$log" "$profile" "$domain" "$device" --hold 0.0001
  fi
  pid=$ECHO_PID
  t0=$(now_s)
  if ! wait_line "$log" "receiving: first pose" 10 >/dev/null; then
    echo "run $i: no pose reached the echo within 10 s"
    fail=1
  fi
  t1=$(now_s)
  frozen=0
  if [ "$end" != duration ]; then
    sleep "$life"
    if [ $((i % 2)) = 0 ]; then kill -STOP "$master_pid"; frozen=1; sleep 0.05; fi
    kill "-$end" "$pid"
  elif [ $((i % 2)) = 0 ]; then
    # Frozen from shortly before the end of the echo's duration (1.2 s after its start).
    sleep 0.9
    kill -STOP "$master_pid"
    frozen=1
  fi
  wait_exit "$pid" 20
  rc=$EXIT_RC
  t2=$(now_s)
  [ "$frozen" = 1 ] && kill -CONT "$master_pid"
  want="signal received"
  [ "$end" = duration ] && want="duration reached"
  if [ "$rc" != 0 ] || ! grep -q "$want" "$log"; then
    echo "FAIL run $i (end: $end, master frozen: $frozen): cdhd-echo exited with $rc"
    tail -3 "$log" | sed 's/^/  /'
    fail=1
  else
    printf "ok   run %d (end: %s, master frozen: %d): exit 0, '%s' (first pose %.1f s after the start, run ended %.1f s after it)\n" \
      "$i" "$end" "$frozen" "$want" "$(echo "$t1 - $t0" | bc)" "$(echo "$t2 - $t1" | bc)"
  fi
done
if ! kill -0 "$master_pid" 2>/dev/null; then
  echo "FAIL: cdhd-master is gone"
  tail -5 "$WORK/master.log"
  fail=1
fi
printf 'total %.1f s\n' "$(echo "$(now_s) - $start" | bc)"
exit $fail
