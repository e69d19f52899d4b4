#!/bin/bash
# DDS Security end to end (deploy/security/make_security.sh; docs/security.md):
#  1. cdhd-master and cdhd-echo with security on (the master with --security DIR, the echo
#     with the generated secure_profiles.xml via FASTRTPS_DEFAULT_PROFILES_FILE) exchange
#     force: the echo source is accepted and the round trip is measured;
#  2. meanwhile four intruders (cdhd-dds-probe) try to write servo_cf as source 2, read
#     measured_cp and send state_command 'disable':
#       nocreds  no credentials at all
#       noperm   a valid certificate of the CA, permissions for the device's status only
#       expired  a certificate of the CA that expired yesterday, permissions of a force
#                source (run under faketime, so that its own Fast DDS accepts it)
#       forged   a valid certificate, permissions granting everything but signed by
#                another CA
#     none of them is accepted by the master (source 2: accepted 0, rejected 0; no sample
#     of an unknown id), none reads a pose or matches the command reader, the master stays
#     enabled, and it logs the rejected participants;
#  3. the console (valid credentials) reads poses and its 'disable' is obeyed (the
#     positive control of the probe);
#  4. the same master + echo run without security: the round trip beside the secure one.
#
#   check_security.sh BUILD_DIR SOURCE_DIR
#
# Environment: CDHD_SECURITY_DOMAIN (90), CDHD_SECURITY_DURATION_S (5: the plain run; the
# secure one lasts until the console is done).
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
. "$(dirname "$0")/dds_session_lib.sh"
domain=${CDHD_SECURITY_DOMAIN:-90}
plain_s=${CDHD_SECURITY_DURATION_S:-5}
PROFILE=cdhd.participant.loopback  # (dds_session_lib.sh functions set $profile, $domain, $device)
DOMAIN=$domain
probe=$BUILD/tests/cdhd-dds-probe
make=$SRC/deploy/security/make_security.sh
WORK=$(mktemp -d)
PIDS=()
cleanup() {
  kill -KILL ${ECHO_PID:-} ${MASTER_PID:-} "${PIDS[@]}" 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT
status=0
check() {  # check DESCRIPTION COMMAND...
  local what=$1
  shift
  if "$@"; then
    echo "ok   $what"
  else
    echo "FAIL $what"
    status=1
  fi
}
dump() {
  for f in "$@"; do echo "--- $f"; tail -n 40 "$f"; done
}
field() {  # field LINE REGEX-with-one-group
  echo "$1" | sed -n "s/$2/\1/p"
}

DEVICE=sec$$
creds=$WORK/creds
{
  "$make" "$creds" --device "$DEVICE" --nodes master,echo,console,noperm:viewer,forged:none &&
    "$make" "$creds" --add --device "$DEVICE" --nodes expired:echo \
      --valid-from "$(date -u -d '-3 days' +%Y%m%d%H%M%SZ)" \
      --valid-until "$(date -u -d '-1 day' +%Y%m%d%H%M%SZ)" &&
    "$make" "$WORK/rogue" --device "$DEVICE" --nodes forged:master
} >"$WORK/make.log" 2>&1 || { cat "$WORK/make.log"; echo "FAIL make_security.sh"; exit 1; }
# forged: the real CA's certificate, permissions granting every topic (publish and
# subscribe '*') signed by a rogue CA, and the rogue CA's governance; locally it trusts the
# rogue CA as its permissions CA, so its own Fast DDS lets it create every endpoint.
sed 's|<topic>.*</topic>|<topic>*</topic>|' "$WORK/rogue/forged/permissions.xml" | uniq \
  >"$creds/forged/permissions.xml"
openssl smime -sign -in "$creds/forged/permissions.xml" -text -out "$creds/forged/permissions.p7s" \
  -signer "$WORK/rogue/ca/ca.pem" -inkey "$WORK/rogue/ca/ca.key"
cp "$WORK/rogue/forged/governance.p7s" "$creds/forged/"
cp "$WORK/rogue/ca/ca.pem" "$creds/forged/permissions_ca.pem"
cat "$WORK/make.log" | grep -v "credentials in"

# --- 1. secure master + echo ----------------------------------------------------------------
secure_s=120  # an upper bound: stopped by SIGTERM after the console
start_master "$WORK/master.log" "$PROFILE" "$DOMAIN" "$DEVICE" "$secure_s" \
  --security "$creds/master"
export FASTRTPS_DEFAULT_PROFILES_FILE=$creds/echo/secure_profiles.xml
start_echo "$WORK/echo.log" cdhd.participant.loopback.secure "$DOMAIN" "$DEVICE"
unset FASTRTPS_DEFAULT_PROFILES_FILE
if ! wait_line "$WORK/echo.log" "receiving: first pose" 30 >/dev/null; then
  echo "FAIL: the secure echo got no pose within 30 s"
  dump "$WORK/master.log" "$WORK/echo.log"
  exit 1
fi
echo "secure master + echo: exchanging force"

# --- 2. intruders -----------------------------------------------------------------------------
run_probe() {  # run_probe NAME [ENV...] -- [ARGS...]
  local name=$1
  shift
  local envs=()
  while [ $# -gt 0 ] && [ "$1" != -- ]; do envs+=("$1"); shift; done
  shift
  env "${envs[@]}" "$probe" --profile "$PROFILE" --domain "$DOMAIN" --device "$DEVICE" \
    --light-qos --duration 4 "$@" >"$WORK/probe_$name.log" 2>&1 &
  PIDS+=($!)
}
intruders=(nocreds noperm forged)
attack=(--write-force 2 --read-pose --send-command disable)
master_lines_before=$(wc -l <"$WORK/master.log")
run_probe nocreds -- "${attack[@]}"
run_probe noperm -- --security "$creds/noperm" "${attack[@]}"
run_probe forged -- --security "$creds/forged" "${attack[@]}"
if command -v faketime >/dev/null; then
  intruders+=(expired)
  # Its own clock two days back (wall clock only): its certificate looks valid to itself.
  run_probe expired DONT_FAKE_MONOTONIC=1 FAKETIME=-2d \
    LD_PRELOAD=/usr/lib/x86_64-linux-gnu/faketime/libfaketime.so.1 -- \
    --security "$creds/expired" "${attack[@]}"
else
  echo "SKIP expired certificate: faketime is not installed (deploy/setup.sh installs it)"
fi
for pid in "${PIDS[@]}"; do wait "$pid" 2>/dev/null; done
PIDS=()
for name in "${intruders[@]}"; do
  line=$(grep "^probe: servo_cf" "$WORK/probe_$name.log" || true)
  echo "intruder $name: ${line:-no result}"
  grep "^probe: .*denied:" "$WORK/probe_$name.log" | sed 's/^/    /' | cut -c1-220
  check "intruder $name: no reader of its servo_cf" \
    test "$(field "$line" '.*servo_cf [a-z]* matched \([0-9]*\).*')" = 0
  check "intruder $name: received no measured_cp" \
    test "$(field "$line" '.*measured_cp [a-z]* matched [0-9]* received \([0-9]*\).*')" = 0
  check "intruder $name: no reader of its state_command" \
    test "$(field "$line" '.*state_command [a-z]* matched \([0-9]*\).*')" = 0
done
if tail -n +"$((master_lines_before + 1))" "$WORK/master.log" | grep -q "state -> DISABLED (command)"; then
  echo "FAIL an intruder's 'disable' reached the master"
  status=1
else
  echo "ok   the master stayed enabled through the intruders"
fi

# --- 3. the console (positive control) -----------------------------------------------------------
sleep 0.5
master_lines=$(wc -l <"$WORK/master.log")
"$probe" --profile "$PROFILE" --domain "$DOMAIN" --device "$DEVICE" --light-qos --duration 2 \
  --security "$creds/console" --read-pose --send-command disable >"$WORK/probe_console.log" 2>&1
line=$(grep "^probe: servo_cf" "$WORK/probe_console.log" || true)
echo "console: ${line:-no result}"
check "console: reads measured_cp" \
  test "$(field "$line" '.*measured_cp [a-z]* matched [0-9]* received \([0-9]*\).*')" -gt 0
check "console: its 'disable' is obeyed" \
  wait_line "$WORK/master.log" "state -> DISABLED \(command\)" 10 "$master_lines"

kill -TERM "$ECHO_PID" "$MASTER_PID" 2>/dev/null
wait "$ECHO_PID" 2>/dev/null
wait_exit "$MASTER_PID" 30
echo_s=$(grep "summary: source 'echo'" "$WORK/master.log" || true)
env_s=$(grep "summary: source 'environment'" "$WORK/master.log" || true)
unknown=$(field "$(grep "samples of unconfigured source ids" "$WORK/master.log")" \
  '.*samples of unconfigured source ids: \([0-9]*\).*')
check "secure echo accepted" test "$(field "$echo_s" '.*accepted \([0-9]*\),.*')" -gt 0 2>/dev/null
check "secure round trip measured" test "$(field "$echo_s" '.*round trip n=\([0-9]*\).*')" -gt 0 2>/dev/null
check "source 2 (the intruders' id): nothing accepted" \
  test "$(field "$env_s" '.*accepted \([0-9]*\),.*')" = 0
check "source 2: nothing even reached the master (rejected 0)" \
  test "$(field "$env_s" '.*rejected \([0-9]*\),.*')" = 0
check "no sample of an unknown source id" test "${unknown:-x}" = 0
# Authentication failures: the participant listener of common/dds logs each rejected
# participant once ("REJECTED"); a permissions document that fails verification is an
# authorisation failure, logged by Fast DDS itself ("Error validating remote permissions").
rejected=$(grep -c "REJECTED: authentication failed" "$WORK/master.log")
unauthorised=$(grep -c "Error validating remote permissions" "$WORK/master.log")
echo "master log: $rejected participant(s) rejected at authentication, $unauthorised permissions document(s) refused:"
grep -E "REJECTED|Error validating remote permissions" "$WORK/master.log" |
  sed 's/\x1b\[[0-9;]*m//g' | cut -c1-200 | sed 's/^/    /'
grep "DDS security: .* authenticated" "$WORK/master.log" | tail -n1 | sed 's/^/    /'
expected_rejected=1  # nocreds
[[ " ${intruders[*]} " == *" expired "* ]] && expected_rejected=2
check "the master logs the participants rejected at authentication (nocreds, expired)" \
  test "$rejected" -ge "$expected_rejected"
check "the master logs the forged permissions" test "$unauthorised" -ge 1
[ "$status" = 0 ] || dump "$WORK/master.log" "$WORK/echo.log"
secure_p50=$(field "$echo_s" '.*round trip n=[0-9]* p50 \([0-9.]*\) us.*')
secure_p99=$(field "$echo_s" '.*p99 \([0-9.]*\) us.*')

# --- 4. the same without security ----------------------------------------------------------------
DEVICE=plain$$
start_master "$WORK/plain_master.log" "$PROFILE" "$DOMAIN" "$DEVICE" "$plain_s"
start_echo "$WORK/plain_echo.log" "$PROFILE" "$DOMAIN" "$DEVICE"
wait_exit "$MASTER_PID" $((plain_s + 30))
kill -TERM "$ECHO_PID" 2>/dev/null
wait "$ECHO_PID" 2>/dev/null
plain_s_line=$(grep "summary: source 'echo'" "$WORK/plain_master.log" || true)
plain_p50=$(field "$plain_s_line" '.*round trip n=[0-9]* p50 \([0-9.]*\) us.*')
plain_p99=$(field "$plain_s_line" '.*p99 \([0-9.]*\) us.*')
check "plain round trip measured" test -n "$plain_p50"
echo "round trip (master's rtt, pose -> echo -> master): secure p50 ${secure_p50:-?} us, p99 ${secure_p99:-?} us; without security p50 ${plain_p50:-?} us, p99 ${plain_p99:-?} us"
exit $status
