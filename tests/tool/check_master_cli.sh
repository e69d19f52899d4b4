#!/usr/bin/env bash
# cdhd-master refuses non-finite and out-of-range numbers, naming the option, before it runs.
# Usage: check_master_cli.sh CDHD_MASTER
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
echo "ok: cdhd-master refuses bad numbers naming the option"
