#!/usr/bin/env bash
# The layering holds in the built binaries: the model tool `cdhd` (device/ on the real-time
# base) links no Fast DDS, the master does. Usage: check_layering.sh CDHD CDHD_MASTER
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
cdhd=$1 master=$2
links() { readelf -d "$1" | grep -E 'NEEDED' | grep -Eq "lib$2"; }
if links "$cdhd" fastrtps || links "$cdhd" fastcdr; then
  echo "FAIL: $cdhd links Fast DDS:"; readelf -d "$cdhd" | grep NEEDED; exit 1
fi
links "$master" fastrtps || { echo "FAIL: the check cannot see Fast DDS in $master"; exit 1; }
echo "ok: cdhd links no Fast DDS; cdhd-master does"
