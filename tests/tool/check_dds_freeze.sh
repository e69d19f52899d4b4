#!/bin/bash
# A frozen peer must not crash the other process: under every participant profile of the
# default set (the shipped XML without the opt-in *.shm ones), cdhd-master (simulated
# device) and cdhd-echo run together while each is frozen in turn (SIGSTOP for FREEZE_S,
# then SIGCONT), CYCLES times; both must exit 0 at the end of their durations and the
# master must write its summary. The profiles run at once, each on its own domain.
#
#   check_dds_freeze.sh BUILD_DIR SOURCE_DIR [PROFILE...]
#
# Environment: CDHD_FREEZE_CYCLES (10), CDHD_FREEZE_S (1.5), CDHD_FREEZE_DOMAIN (base, 60).
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
shift 2
. "$(dirname "$0")/dds_session_lib.sh"
cycles=${CDHD_FREEZE_CYCLES:-10}
freeze=${CDHD_FREEZE_S:-1.5}
gap=0.3
base_domain=${CDHD_FREEZE_DOMAIN:-60}
if [ $# -gt 0 ]; then
  profiles=("$@")
else
  mapfile -t profiles < <(default_participant_profiles "$SRC/deploy/dds/cdhd_profiles.xml")
fi
[ ${#profiles[@]} -gt 0 ] || { echo "no participant profiles found" >&2; exit 1; }
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
# Master duration: start-up + the freeze cycles + a margin; the echo outlives it.
duration=$(echo "3 + $cycles * ($freeze + $gap) + 2" | bc)

one_profile() {
  profile=$1 domain=$2 dir=$WORK/$1
  mkdir -p "$dir"
  device=freeze$$_$domain
  start_echo "$dir/echo.log" "$profile" "$domain" "$device" --duration "$(echo "$duration + 3" | bc)"
  echo_pid=$ECHO_PID
  start_master "$dir/master.log" "$profile" "$domain" "$device" "$duration" \
    --summary-file "$dir/summary.json"
  master_pid=$MASTER_PID
  if ! wait_line "$dir/echo.log" "receiving: first pose" 3 >/dev/null; then
    echo "$profile: no pose reached the echo within 3 s" >"$dir/result"
  fi
  for i in $(seq 1 "$cycles"); do
    if [ $((i % 2)) = 1 ]; then pid=$master_pid; else pid=$echo_pid; fi
    kill -STOP "$pid" 2>/dev/null
    sleep "$freeze"
    kill -CONT "$pid" 2>/dev/null
    sleep "$gap"
  done
  wait_exit "$master_pid" $((${duration%.*} + 15))
  master_rc=$EXIT_RC
  wait_exit "$echo_pid" 20
  echo_rc=$EXIT_RC
  {
    [ "$master_rc" = 0 ] || echo "$profile: cdhd-master exited with $master_rc"
    [ "$echo_rc" = 0 ] || echo "$profile: cdhd-echo exited with $echo_rc"
    [ -s "$dir/summary.json" ] || echo "$profile: no master summary"
    grep -h -i "exception\|abort\|terminate" "$dir/master.log" "$dir/echo.log" | head -3
  } >>"$dir/result"
}

start=$(now_s)
pids=()
for i in "${!profiles[@]}"; do
  one_profile "${profiles[$i]}" $((base_domain + i)) &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
status=0
for p in "${profiles[@]}"; do
  silences=$(grep -c "silent for" "$WORK/$p/echo.log")
  if [ -s "$WORK/$p/result" ]; then
    status=1
    echo "FAIL $p:"
    sed 's/^/  /' "$WORK/$p/result"
    echo "  --- master log (tail)"; tail -5 "$WORK/$p/master.log" | sed 's/^/  /'
    echo "  --- echo log (tail)"; tail -5 "$WORK/$p/echo.log" | sed 's/^/  /'
  else
    echo "ok   $p: $cycles freezes of $freeze s (the echo reported $silences silences of measured_cp), both exited 0, summary written"
  fi
done
printf 'total %.1f s\n' "$(echo "$(now_s) - $start" | bc)"
exit $status
