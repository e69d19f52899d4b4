#!/usr/bin/env bash
# The layering holds in the built binaries: the model tool `cdhd` (device/ on the real-time
# base) links no Fast DDS, the master does; and in the sources, no production header includes a
# simulator (sim_device.hpp, can_drive_sim.hpp: only each other and .cpp files may).
# Usage: check_layering.sh CDHD CDHD_MASTER
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
cdhd=$1 master=$2
links() { readelf -d "$1" | grep -E 'NEEDED' | grep -Eq "lib$2"; }
if links "$cdhd" fastrtps || links "$cdhd" fastcdr; then
  echo "FAIL: $cdhd links Fast DDS:"; readelf -d "$cdhd" | grep NEEDED; exit 1
fi
links "$master" fastrtps || { echo "FAIL: the check cannot see Fast DDS in $master"; exit 1; }
src=$(cd "$(dirname "$0")/../.." && pwd)
sims='cdhd/device/(sim_device|can_drive_sim)\.hpp'
bad=$(grep -rlE "#include \"$sims\"" "$src"/*/include "$src"/*/*/include 2>/dev/null |
  grep -vE '/(sim_device|can_drive_sim)\.hpp$' || true)
if [ -n "$bad" ]; then
  echo "FAIL: production headers include a simulator:"; echo "$bad"; exit 1
fi
grep -rqE "#include \"$sims\"" "$src"/device/include ||
  { echo "FAIL: the check cannot see the simulators' own includes under $src"; exit 1; }
echo "ok: cdhd links no Fast DDS; cdhd-master does; no production header includes a simulator"
