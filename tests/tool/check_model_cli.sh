#!/usr/bin/env bash
# `cdhd model` end to end: valid JSON with the fields users rely on, DPK from the printed
# lengths recovers the pose, malformed, non-finite or absurd input exits non-zero with a message
# naming the option, and no result with a non-finite number in it is "ok".
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
cdhd="$1"
py=/usr/bin/python3
out=$("$cdhd" model --pose 5,-35,-8,2,-3,4,25 --wrench 3,-1,2,50,-20,10,120)
echo "$out" | "$py" -c '
import json, sys, math
d = json.load(sys.stdin)
assert d["status"] == "ok", d["status"]
assert len(d["lengths_mm"]) == 8 and len(d["tensions_N"]) == 18 and len(d["t0"]) == 18
assert abs(math.sqrt(sum(x * x for x in d["t0"])) - 1) < 1e-9
g = d["geometry"]
assert all(g["t_min_N"] - 1e-9 <= t <= g["t_max_N"] + 1e-9 for t in d["tensions_N"])
assert d["residual_scaled"] < 1e-6, d["residual_scaled"]
assert set(d["points_mm"]) == {"C1", "C2", "C3", "C4", "C5", "C6"}
s = d["force_scale"]
assert all(abs(r - s * w) < 1e-6 for r, w in zip(d["rendered_wrench"], d["wrench_N_Nmm"]))
print(",".join(repr(q) for q in d["lengths_mm"]))
' > /tmp/cdhd_cli_lengths.$$
lengths=$(cat /tmp/cdhd_cli_lengths.$$)
rm -f /tmp/cdhd_cli_lengths.$$
"$cdhd" model --lengths "$lengths" | "$py" -c '
import json, sys
d = json.load(sys.stdin)["dpk"]
want = [5, -35, -8, 2, -3, 4, 25]
assert d["converged"], d
assert all(abs(a - b) < 1e-6 for a, b in zip(d["pose_mm_deg"], want)), d["pose_mm_deg"]
'
# Lengths no pose of this design has (one cable 10 mm longer): the least-squares fit is not
# called ok, it says "inconsistent" with its residual and exits 1 (a runtime answer, not ok).
bad=$(echo "$lengths" | "$py" -c 'import sys; q = [float(x) for x in sys.stdin.read().split(",")]; q[2] += 10; print(",".join(map(repr, q)))')
rc=0
out=$("$cdhd" model --lengths "$bad") || rc=$?
[ "$rc" = 1 ] || { echo "inconsistent lengths: exit $rc, expected 1: $out" >&2; exit 1; }
echo "$out" | "$py" -c '
import json, sys
d = json.load(sys.stdin)["dpk"]
assert d["status"] == "inconsistent", d
assert d["residual_mm"] > d["max_residual_mm"] == 0.5, d
assert "residual" in d["error"], d
'
# A looser bound accepts the same fit.
"$cdhd" model --lengths "$bad" --max-residual 50 | "$py" -c '
import json, sys
d = json.load(sys.stdin)["dpk"]
assert d["status"] == "ok", d
'
fails() {
  local err
  if err=$("$cdhd" "$@" 2>&1 >/dev/null); then echo "accepted: $*" >&2; exit 1; fi
  [ -n "$err" ] || { echo "no message for: $*" >&2; exit 1; }
}
fails model --pose 0,nan,0,0,0,0,20
fails model --pose 0,0,0,0,0,0,inf
fails model --pose 1,2,3
fails model --pose 0,-40,-10,0,0,0,27.5 --wrench 1,2,x,0,0,0,0
fails model --lengths 1,2,3,4,5,6,7,nan
fails model --config /nonexistent.yaml --pose 0,-40,-10,0,0,0,27.5

# The message names the option.
names() {
  local option="$1" err
  shift
  if err=$("$cdhd" "$@" 2>&1 >/dev/null); then echo "accepted: $*" >&2; exit 1; fi
  case "$err" in *"$option"*) ;; *) echo "message does not name $option: $err" >&2; exit 1 ;; esac
}
names --wrench model --pose 0,-40,-10,0,0,0,27.5 --wrench nan,0,0,0,0,0,0
names --wrench model --pose 0,-40,-10,0,0,0,27.5 --wrench 0,0,0,0,0,0,-inf
names --wrench model --pose 0,-40,-10,0,0,0,27.5 --wrench 1e400,0,0,0,0,0,0
names --pose model --pose 1e300,-40,-10,0,0,0,27.5
names --pose model --pose 0,-40,-10,0,0,1e6,27.5
names --lengths model --lengths 300,300,300,300,300,300,300,-1
names --guess model --lengths 300,300,300,300,300,300,300,300 --guess 0,0,0,0,0,0,inf
names --tilt workspace corners --tilt nan
names --roll workspace corners --roll inf
names --rho workspace corners --rho nan,35
names --rho workspace corners --rho 35,20
names --centre workspace volume --centre 0,nan,0
names --tolerance workspace volume --tolerance inf
names --tolerance workspace volume --tolerance 1e-300
names --theta workspace volume --translational --theta 0,0,nan
names --params workspace corners --params 1,2,3
names --time-limit timeout 60 "$cdhd" design --time-limit inf
names --min-margin timeout 60 "$cdhd" design --min-margin nan
names --criterion workspace boundaries --criterion active

# A finite wrench so large that the tensions overflow: an error naming what is non-finite,
# never "ok" with nulls.
set +e
out=$("$cdhd" model --pose 0,-40,-10,0,0,0,27.5 --wrench 1e308,0,0,0,0,0,0 2>/tmp/cdhd_cli_err.$$)
rc=$?
set -e
err=$(cat /tmp/cdhd_cli_err.$$)
rm -f /tmp/cdhd_cli_err.$$
[ "$rc" -ne 0 ] || { echo "non-finite result exits 0" >&2; exit 1; }
case "$err" in *non-finite*tensions_N*) ;; *) echo "stderr does not name tensions_N: $err" >&2; exit 1 ;; esac
echo "$out" | "$py" -c '
import json, sys
d = json.load(sys.stdin)
assert d["status"] == "error", d["status"]
assert "tensions_N" in d["error"], d["error"]
'

# A design name outside the allowed characters (quotes, backslashes) is refused naming the field.
cfg=$(mktemp --suffix=.yaml)
sed 's/^name: .*/name: '"'"'a "quoted" \\ name'"'"'/' "$(dirname "$0")/../../deploy/configs/best_design.yaml" > "$cfg"
if out=$("$cdhd" model -c "$cfg" --pose 0,-40,-10,0,0,0,27.5 2>&1); then
  echo "FAIL: a quoted design name was accepted"; exit 1
fi
grep -q "name: must match" <<<"$out" || { echo "FAIL: the refusal does not name the field: $out"; exit 1; }
rm -f "$cfg"
echo "cdhd model CLI: ok"
