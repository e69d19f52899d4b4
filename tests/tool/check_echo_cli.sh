#!/bin/bash
# cdhd-echo refuses non-finite and out-of-range numbers, naming the option (it must not
# start: `--duration nan` used to run forever).
#
#   check_echo_cli.sh PATH_TO_CDHD_ECHO
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
echo_bin=$1
status=0
check() {
  option=$1
  shift
  out=$(timeout 5 "$echo_bin" --profile cdhd.participant.loopback --domain 79 "$@" 2>&1)
  rc=$?
  if [ "$rc" = 124 ]; then
    echo "FAIL $*: still running after 5 s"
    status=1
  elif [ "$rc" = 0 ]; then
    echo "FAIL $*: accepted"
    status=1
  elif ! echo "$out" | grep -q -- "$option"; then
    echo "FAIL $*: the error does not name $option: $out"
    status=1
  else
    echo "ok   $*: refused ($(echo "$out" | head -1))"
  fi
}
for v in nan NaN inf -inf -1 x; do check --duration --duration "$v"; done
for v in nan inf 0 -0.01; do check --hold --hold "$v"; done
check --stiffness --stiffness nan
check --stiffness --stiffness -1
check --damping --damping inf
check --max-force --max-force nan
check --max-force --max-force 0
check --grasp-moment --grasp-moment nan
check --anchor --anchor 0 nan 0
check --force --force inf 0 0
check --torque --torque 0 0 -nan
check --anchor --anchor 0,nan,0
check --anchor --anchor 0,1
check --force --force 1,inf,0
# The comma form its help shows is accepted, like the space form.
for a in "--anchor 0,-0.04,-0.01" "--anchor 0 -0.04 -0.01" "--force 0,0,1 --torque 0,0.01,0"; do
  # shellcheck disable=SC2086
  if ! timeout 10 "$echo_bin" --profile cdhd.participant.loopback --domain 79 --duration 0.1 \
    $a >/dev/null 2>&1; then
    echo "FAIL $a: refused"
    status=1
  else
    echo "ok   $a: accepted"
  fi
done
"$echo_bin" --help | grep -q "test spring force source" || { echo "FAIL: --help does not say what it is"; status=1; }
"$echo_bin" --version | grep -Eq "^cdhd-echo [0-9]+\.[0-9]+\.[0-9]+$" || { echo "FAIL: --version"; status=1; }
# A valid command line still runs (and stops at its duration).
if ! timeout 10 "$echo_bin" --profile cdhd.participant.loopback --domain 79 --duration 0.3 \
  --hold 0.02 --stiffness 10 >/dev/null 2>&1; then
  echo "FAIL: a valid command line did not run to its duration"
  status=1
fi
exit $status
