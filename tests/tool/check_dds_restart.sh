#!/bin/bash
# A restarted force source is picked up fast: while cdhd-master runs, cdhd-echo is killed
# (SIGKILL) and started again, RESTARTS times per profile. Two times are checked:
#  - discovery: from the echo's DDS entities created to its first pose (the echo logs it),
#    within BOUND_S (target 200 ms, docs/dds.md "Discovery timing"; the bound has margin
#    for a loaded CI machine);
#  - total: from the restart (just before exec) to the first pose, within TOTAL_BOUND_S
#    (process start-up, 100-350 ms on a loaded 2-core VM, is not DDS's).
# With Fast DDS's default discovery timing both were 1.2-2.6 s. Also prints when the master
# logged the source active again.
#
#   check_dds_restart.sh BUILD_DIR [PROFILE...]   (default: cdhd.participant.loopback)
#
# Environment: CDHD_RESTARTS (3), CDHD_RESTART_BOUND_S (0.5), CDHD_RESTART_TOTAL_BOUND_S
# (1.0), CDHD_RESTART_DOMAIN (70).
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
shift
. "$(dirname "$0")/dds_session_lib.sh"
[ $# -gt 0 ] || set -- cdhd.participant.loopback
restarts=${CDHD_RESTARTS:-3}
bound=${CDHD_RESTART_BOUND_S:-0.5}
total_bound=${CDHD_RESTART_TOTAL_BOUND_S:-1.0}
domain=${CDHD_RESTART_DOMAIN:-70}
WORK=$(mktemp -d)
cleanup() {
  kill -KILL ${ECHO_PID:-} ${MASTER_PID:-} 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT
status=0
for profile in "$@"; do
  device=restart$$_$domain
  duration=$(echo "5 + $restarts * 3" | bc)  # stopped by a signal before
  start_master "$WORK/master.log" "$profile" "$domain" "$device" "$duration"
  start_echo "$WORK/echo0.log" "$profile" "$domain" "$device"
  if ! wait_line "$WORK/echo0.log" "receiving: first pose" 5 >/dev/null; then
    echo "FAIL $profile: the first echo got no pose within 5 s"
    status=1
    kill -KILL "$ECHO_PID" "$MASTER_PID" 2>/dev/null
    wait 2>/dev/null
    domain=$((domain + 1))
    continue
  fi
  sleep 0.5
  worst=0
  worst_total=0
  for i in $(seq 1 "$restarts"); do
    kill -KILL "$ECHO_PID"
    wait "$ECHO_PID" 2>/dev/null
    sleep 0.5  # the master sees the source lost
    master_lines=$(wc -l <"$WORK/master.log")
    t0=$(now_s)
    start_echo "$WORK/echo$i.log" "$profile" "$domain" "$device"
    if line=$(wait_line "$WORK/echo$i.log" "receiving: first pose" 5); then
      pickup=$(echo "$(line_time "$line") - $t0" | bc)
      # spdlog stamps have ms resolution: the start may look up to 1 ms "late".
      pickup=$(echo "if ($pickup < 0) 0 else $pickup" | bc)
    else
      pickup=99
    fi
    internal=$(echo "${line:-}" | sed -n 's/.*first pose \([0-9.]*\) ms after start.*/\1/p')
    discovery=$(echo "${internal:-99000} / 1000" | bc -l)
    # The master logs only its first few source losses and returns (a loaded host flaps).
    if mline=$(wait_line "$WORK/master.log" "active: fading in" 0.3 "$master_lines"); then
      mpick=$(printf '%.3f s' "$(echo "$(line_time "$mline") - $t0" | bc)")
    else
      mpick="(not logged)"
    fi
    verdict=ok
    if [ "$(echo "$discovery > $bound || $pickup > $total_bound" | bc)" = 1 ]; then
      verdict=FAIL
      status=1
    fi
    printf '%-4s %s restart %d: discovery %.3f s (bound %s s), total %.3f s after the restart (bound %s s); master: source active after %s\n' \
      "$verdict" "$profile" "$i" "$discovery" "$bound" "$pickup" "$total_bound" "$mpick"
    [ "$(echo "$discovery > $worst" | bc)" = 1 ] && worst=$discovery
    [ "$(echo "$pickup > $worst_total" | bc)" = 1 ] && worst_total=$pickup
    sleep 0.2
  done
  printf '%s: worst discovery %.3f s, worst total %.3f s\n' "$profile" "$worst" "$worst_total"
  kill -TERM "$ECHO_PID" "$MASTER_PID" 2>/dev/null
  wait "$ECHO_PID" 2>/dev/null
  wait_exit "$MASTER_PID" 20
  domain=$((domain + 1))
done
exit $status
