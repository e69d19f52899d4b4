#!/usr/bin/env bash
# cdhd-master refuses non-finite and out-of-range numbers, naming the option, before it runs.
# Usage: check_master_cli.sh CDHD_MASTER
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -uo pipefail
master=$1
for args in "--duration nan" "--duration inf" "--duration -1" "--wait-timeout nan" \
            "--rate nan" "--rate 1e9" "--rate 50"; do
  opt=${args%% *}
  if out=$(timeout 10 "$master" --no-dds $args 2>&1); then
    echo "FAIL: cdhd-master $args was accepted"; exit 1
  fi
  grep -q -- "$opt" <<<"$out" || { echo "FAIL: cdhd-master $args: the error does not name $opt: $out"; exit 1; }
done
# --version answers without running; the summary carries the version and says when the run
# was never enabled (and does not when it was).
ver=$("$master" --version) && [[ "$ver" =~ ^cdhd-master\ [0-9]+\.[0-9]+\.[0-9]+$ ]] ||
  { echo "FAIL: cdhd-master --version: $ver"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for enable in "" --enable; do
  timeout 30 "$master" --no-dds --duration 1 --priority 0 $enable --summary-file "$tmp/s.json" \
    >"$tmp/log" 2>&1 || { echo "FAIL: cdhd-master --no-dds $enable:"; cat "$tmp/log"; exit 1; }
  /usr/bin/python3 - "$tmp/s.json" "$enable" "${ver#cdhd-master }" <<'PY' || { cat "$tmp/log"; exit 1; }
import json, sys
d = json.load(open(sys.argv[1]))
never = [w for w in d["warnings"] if "without ever being enabled" in w]
assert d["version"] == sys.argv[3], d["version"]
if sys.argv[2]:
    assert not never, (d["state"], d["warnings"])
else:
    assert never, d["warnings"]
PY
done
echo "ok: cdhd-master refuses bad numbers naming the option; --version; summary warnings"
