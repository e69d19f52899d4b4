#!/usr/bin/env bash
# The layering holds in the built binaries and in the sources:
# - the model tool `cdhd` links no Fast DDS, the master does; `cdhd` holds no drives code;
# - device/ rooms point one way: model <- sim <- drives <- the registry (device/include): the
#   model includes no header of the simulator, the drives or the registry, and its library
#   refers to none of their symbols; the simulator includes none of the drives or the
#   registry; the drives do not include the registry;
# - no production header includes a simulator (sim_device.hpp, can_drive_sim.hpp: only each
#   other and .cpp files may).
# The rooms' header names come from their folders, so a header added to a room is checked too.
# Usage: check_layering.sh CDHD CDHD_MASTER LIBCDHD_MODEL LIBCDHD_DRIVES
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
cdhd=$1 master=$2 model_lib=$3 drives_lib=$4
fail() { echo "FAIL: $*"; exit 1; }
links() { readelf -d "$1" | grep -E 'NEEDED' | grep -Eq "lib$2"; }
if links "$cdhd" fastrtps || links "$cdhd" fastcdr; then
  echo "FAIL: $cdhd links Fast DDS:"; readelf -d "$cdhd" | grep NEEDED; exit 1
fi
links "$master" fastrtps || fail "the check cannot see Fast DDS in $master"

src=$(cd "$(dirname "$0")/../.." && pwd)
dev=$src/device
# "a|b|c": the headers of a room (without .hpp).
room() { (cd "$1/include/cdhd/device" && ls -- *.hpp) | sed 's/\.hpp$//' | paste -sd'|'; }
model=$(room "$dev/model") sim=$(room "$dev/sim") drives=$(room "$dev/drives") top=$(room "$dev")
[ -n "$model" ] && [ -n "$sim" ] && [ -n "$drives" ] && [ -n "$top" ] ||
  fail "the check cannot see the rooms' headers under $dev"
# The files under $1 that include one of the headers $2.
includers() { grep -rlE "#include \"cdhd/device/($2)\.hpp\"" "$1" || true; }
bad=$(includers "$dev/model" "$sim|$drives|$top")
[ -z "$bad" ] || fail "the model includes the simulator, the drives or the registry: $bad"
bad=$(includers "$dev/sim" "$drives|$top")
[ -z "$bad" ] || fail "the simulated device includes the drives or the registry: $bad"
bad=$(includers "$dev/drives" "$top")
[ -z "$bad" ] || fail "the drives include the registry: $bad"
[ -n "$(includers "$dev/drives" "$model")" ] || fail "the check cannot see the drives' includes"

# In the built code: the model library refers to no symbol of the rooms above it, the model
# tool contains none of the drives.
upper='cdhd::device::(can::|canopen::|CanDevice|SimDevice|DriveSim|parse_can_config|parse_sim_config|make_device|register_backend)'
# (nm's whole output first: grep -q would stop reading it, and pipefail count nm's SIGPIPE.)
symbols=$(nm -C --defined-only "$drives_lib" 2>/dev/null)
grep -Eq "$upper" <<<"$symbols" || fail "the check cannot see the drives' symbols in $drives_lib"
symbols=$(nm -C --undefined-only "$model_lib" 2>/dev/null)
bad=$(grep -E "$upper" <<<"$symbols" | sort -u | head -5 || true)
[ -z "$bad" ] || fail "$model_lib refers to the simulator, the drives or the registry: $bad"
symbols=$(nm -C "$cdhd")
bad=$(grep -E "$upper" <<<"$symbols" | head -5 || true)
[ -z "$bad" ] || fail "$cdhd contains drives or simulator code: $bad"

sims='cdhd/device/(sim_device|can_drive_sim)\.hpp'
bad=$(grep -rlE "#include \"$sims\"" "$src"/*/include "$src"/*/*/include 2>/dev/null |
  grep -vE '/(sim_device|can_drive_sim)\.hpp$' || true)
[ -z "$bad" ] || fail "production headers include a simulator: $bad"
grep -rqE "#include \"$sims\"" "$dev"/drives/include ||
  fail "the check cannot see the simulators' own includes under $dev/drives/include"
echo "ok: cdhd links no Fast DDS and no drives; cdhd-master links Fast DDS; model <- sim <-" \
  "drives <- registry; no production header includes a simulator"
