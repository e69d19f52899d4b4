#!/bin/bash
# The systemd units of deploy/systemd: `systemd-analyze verify` accepts them (with stand-in
# executables at their ExecStart paths), and every service carries the real-time settings
# the loop needs and a clean-stop / restart policy; each has an example EnvironmentFile.
#
#   check_systemd_units.sh SOURCE_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
SRC=$1
UNITS="$SRC/deploy/systemd"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
fail=0
bad() { echo "FAIL $*"; fail=1; }

services="cdhd-master cdhd-mapper cdhd-robot-sim cdhd-virtual-env"
for s in $services; do
  f="$UNITS/$s.service"
  [ -f "$f" ] || { bad "$s.service missing"; continue; }
  for key in "LimitRTPRIO=[0-9]" "LimitMEMLOCK=infinity" "CPUAffinity=[0-9]" \
    "Restart=(on-failure|always)" "RestartSec=" "EnvironmentFile=/etc/cdhd/$s.env" \
    "KillSignal=SIGTERM" "TimeoutStopSec=" "PartOf=cdhd.target" "WantedBy=cdhd.target" \
    "ExecStart=/opt/cdhd/bin/$s "; do
    grep -Eq "^$key" "$f" || bad "$s.service: no $key"
  done
  env="$UNITS/env/$s.env"
  [ -f "$env" ] || bad "$s: no example env/$s.env"
  # Every variable the ExecStart uses is set by an example env file.
  for var in $(grep '^ExecStart=' "$f" | grep -o '\$[A-Z_]*' | tr -d '$'); do
    grep -q "^$var=" "$UNITS/env/"*.env || bad "$s: \$$var set by no env file"
  done
done
grep -q "^Wants=.*cdhd-master.service" "$UNITS/cdhd.target" || bad "cdhd.target does not want the master"
for s in $services; do
  grep -q "$s.service" "$UNITS/cdhd.target" || bad "cdhd.target does not want $s"
done

if command -v systemd-analyze >/dev/null 2>&1; then
  # Stand-in executables at /opt/cdhd/bin/... are not ours to create: verify copies whose
  # ExecStart points into the scratch directory instead.
  mkdir -p "$WORK/bin" "$WORK/units"
  for s in $services; do
    printf '#!/bin/sh\nexit 0\n' >"$WORK/bin/$s"
    chmod +x "$WORK/bin/$s"
    sed "s|/opt/cdhd/bin/|$WORK/bin/|" "$UNITS/$s.service" >"$WORK/units/$s.service"
  done
  cp "$UNITS/cdhd.target" "$WORK/units/"
  out=$(cd "$WORK/units" && SYSTEMD_LOG_LEVEL=warning systemd-analyze verify --man=no \
    ./*.service ./cdhd.target 2>&1)
  # Only our units' lines count (the host's own units may warn about themselves).
  ours=$(echo "$out" | grep -E "cdhd[-a-z]*\.(service|target)" | grep -v "^$" || true)
  if [ -n "$ours" ]; then
    bad "systemd-analyze verify:"
    echo "$ours"
  else
    echo "ok   systemd-analyze verify: no complaint about the cdhd units"
  fi
else
  echo "skip systemd-analyze (not installed): the keys were checked by name"
fi
[ $fail -eq 0 ] && echo "ok   units: real-time limits, affinity, restart, clean stop, env files"
exit $fail
