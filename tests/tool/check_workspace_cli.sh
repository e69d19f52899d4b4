#!/usr/bin/env bash
# `cdhd workspace` end to end: every output names its criterion and wrench definition, a
# centre outside the workspace warns and exits 1, a result that is not ok (volume, boundaries,
# report, in one wording), every number is finite and every numeric key carries its unit,
# and the comparison criterion paper-active-only is only used when asked for.
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -euo pipefail
cdhd="$1"
py=/usr/bin/python3
configs="$(dirname "$0")/../../deploy/configs"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Runs a command that must exit with code $1 and warn on stderr; its stdout goes to $tmp/out.json.
expect_exit() {
  local want="$1" rc=0
  shift
  "$cdhd" "$@" >"$tmp/out.json" 2>"$tmp/err" || rc=$?
  [ "$rc" -eq "$want" ] || { echo "exit $rc, want $want: $*" >&2; cat "$tmp/err" >&2; exit 1; }
}
check() { "$py" -c "import json, sys; d = json.load(open('$1')); $2"; }

# Every number finite (no null, NaN or inf) and every numeric key carrying its unit like
# `cdhd model`'s (_mm, _mm3, _deg, _s), or one of the named counts, indices and ratios.
cat >"$tmp/keys.py" <<'PY'
import json, math, re, sys
UNITLESS = {"subdivisions", "ray_samples", "threads", "rays", "rays_at_frame", "rays_with_gap",
            "evaluations", "ray", "direction", "margin", "worst_margin", "worst_corner",
            "weakest_cable", "limiting_cable", "limiting_margin", "cost", "box_scale",
            "conditioning", "generations", "runs", "worst_corner_margin"}
OLD = {"seconds", "lower", "upper", "x_mm", "y_mm", "z_mm", "theta_x_deg", "theta_y_deg",
       "theta_z_deg"}
UNIT = re.compile(r"_(mm|mm3|deg|s)$")
bad = []
def walk(v, key, path):
    if isinstance(v, dict):
        for k, x in v.items():
            if k in OLD and not isinstance(x, list):
                bad.append("old key %s.%s" % (path, k))
            walk(x, k, path + "." + k)
    elif isinstance(v, list):
        for x in v:
            walk(x, key, path)
    elif v is None:
        bad.append("null at %s" % path)
    elif isinstance(v, bool) or isinstance(v, str):
        pass
    elif isinstance(v, (int, float)):
        if not math.isfinite(v):
            bad.append("non-finite %s" % path)
        if not UNIT.search(key) and key not in UNITLESS:
            bad.append("no unit: %s" % path)
for f in sys.argv[1:]:
    walk(json.load(open(f)), "", f)
if bad:
    sys.exit("\n".join(sorted(set(bad))))
PY
keys() { "$py" "$tmp/keys.py" "$@" || { echo "JSON keys or numbers: $*" >&2; exit 1; }; }

# Table I (docs/model.md §7 reading): the centre is outside under the physical criterion.
expect_exit 1 workspace report -c "$configs/table1.yaml" -o "$tmp/report" --no-pictures -n 4 -t 2
grep -q "warning: the centre" "$tmp/err" || { echo "report: no warning" >&2; exit 1; }
for f in "$tmp/out.json" "$tmp/report/summary.json"; do
  check "$f" '
assert d["status"] == "centre-outside", d["status"]
assert d["criterion"] == "physical" and d["wrench_definition"] == "whole-hand"
assert d["warnings"] and not d["useful"]["centre_inside"]
assert d["useful"]["volume_mm3"] == 0
assert {"frame_min_mm", "frame_max_mm", "anchors_mm", "centre_mm", "handle_length_mm"} <= set(d["geometry"])
'
done
keys "$tmp/report/summary.json"
version=$(sed -n 's/^project(cdhd VERSION \([0-9.]*\).*/\1/p' "$(dirname "$0")/../../CMakeLists.txt")
check "$tmp/report/summary.json" "assert d['version'] == '$version', d.get('version')"
expect_exit 1 workspace volume -c "$configs/table1.yaml" -n 4 -t 2
grep -q "warning: the centre" "$tmp/err" || { echo "volume: no warning" >&2; exit 1; }
check "$tmp/out.json" 'assert d["status"] == "centre-outside" and d["volume"]["volume_mm3"] == 0'
keys "$tmp/out.json"
expect_exit 1 workspace boundaries -c "$configs/table1.yaml"
check "$tmp/out.json" 'assert d["status"] == "centre-outside" and not d["centre_inside"]'

# A constructed config whose centre (inside the frame box, high at the back) is outside every
# workspace: report warns in volume's words and exits 1 like volume.
sed 's/^centre:.*/centre: [0, 300, 280]/' "$configs/best_design.yaml" >"$tmp/off.yaml"
grep -q '^centre: \[0, 300, 280\]' "$tmp/off.yaml" || { echo "off-centre config not made" >&2; exit 1; }
expect_exit 1 workspace volume -c "$tmp/off.yaml" -n 4 -t 2
grep "^warning: " "$tmp/err" >"$tmp/volume.warn"
[ -s "$tmp/volume.warn" ] || { echo "volume (off-centre): no warning" >&2; exit 1; }
expect_exit 1 workspace report -c "$tmp/off.yaml" -o "$tmp/off" --no-pictures -n 4 -t 2
grep -qxF -f "$tmp/volume.warn" "$tmp/err" ||
  { echo "report does not warn in volume's words:" >&2; cat "$tmp/volume.warn" "$tmp/err" >&2; exit 1; }
check "$tmp/off/summary.json" '
assert d["status"] == "centre-outside", d["status"]
assert d["geometry"]["centre_mm"] == [0, 300, 280]
assert not d["useful"]["centre_inside"] and not d["translational"]["centre_inside"]
assert len(d["warnings"]) == 3 and all("(0, 300, 280) mm" in w for w in d["warnings"])
'
keys "$tmp/off/summary.json"
# Outside the useful workspace only (100 mm to the side: inside the translational one and the
# full workspace): still a warning and exit 2.
expect_exit 1 workspace report -c "$configs/best_design.yaml" --centre 100,-40,-10 -o "$tmp/side" \
  --no-pictures -n 4 -t 2
check "$tmp/side/summary.json" '
assert d["status"] == "centre-outside"
assert not d["useful"]["centre_inside"] and d["translational"]["centre_inside"]
assert d["translational"]["volume_mm3"] > 0 and d["central_boundaries"]["centre_inside"]
assert len(d["warnings"]) == 1 and "outside the useful workspace" in d["warnings"][0]
'
grep -q "^warning: the centre (100, -40, -10) mm is outside the useful workspace" "$tmp/err" ||
  { echo "report (side): no warning" >&2; cat "$tmp/err" >&2; exit 1; }

# The comparison criterion, asked for by name: Table I's centre pose is inside it.
expect_exit 0 workspace boundaries -c "$configs/table1.yaml" --criterion paper-active-only
check "$tmp/out.json" '
assert d["status"] == "ok" and d["criterion"] == "paper-active-only" and d["centre_inside"]
assert d["x"]["lower_mm"] < 0 < d["x"]["upper_mm"]
assert d["theta_x"]["lower_deg"] < 0 < d["theta_x"]["upper_deg"]
assert d["rho"]["lower_deg"] < d["rho"]["upper_deg"]
'
keys "$tmp/out.json"

# A design whose centre is inside: report exits 0 and writes everything.
expect_exit 0 workspace report -c "$configs/best_design.yaml" -o "$tmp/best" --no-pictures -n 4 -t 2
check "$tmp/best/summary.json" '
assert d["status"] == "ok" and d["criterion"] == "physical" and "warnings" not in d
assert d["useful"]["centre_inside"] and d["useful"]["volume_mm3"] > 0
assert d["central_boundaries"]["centre_inside"]
b = d["central_boundaries"]
for a in ("x", "y", "z"):
    assert b[a]["lower_mm"] < 0 < b[a]["upper_mm"] - b[a]["lower_mm"], a
for a in ("theta_x", "theta_y", "theta_z", "rho"):
    assert b[a]["lower_deg"] < b[a]["upper_deg"], a
for a in ("useful", "translational"):
    assert d[a]["elapsed_s"] >= 0 and "seconds" not in d[a]
'
keys "$tmp/best/summary.json"
head -1 "$tmp/best/useful.csv" | grep -qx 'ray,ux,uy,uz,x_mm,y_mm,z_mm,distance_mm,limit_mm,reached_limit,gap,reentry_mm' ||
  { echo "useful.csv: header without units" >&2; exit 1; }
"$py" - "$tmp/best/useful.csv" "$tmp/best/translational.csv" <<'PY'
import csv, math, sys
for f in sys.argv[1:]:
    rows = list(csv.DictReader(open(f)))
    assert len(rows) == 66, (f, len(rows))  # n = 4: 4n^2 + 2 rays
    for r in rows:
        assert all(math.isfinite(float(v)) for v in r.values()), (f, r)
        assert 0 < float(r["distance_mm"]) <= float(r["limit_mm"]) + 1e-6, (f, r)
PY
for f in useful.csv useful.ply translational.csv translational.ply; do
  [ -s "$tmp/best/$f" ] || { echo "report: $f missing" >&2; exit 1; }
done
for sub in corners box; do
  expect_exit 0 workspace "$sub" -c "$configs/best_design.yaml"
  check "$tmp/out.json" 'assert d["status"] == "ok" and d["criterion"] == "physical" and len(d["centre_mm"]) == 3'
  keys "$tmp/out.json"
done
expect_exit 0 workspace boundaries -c "$configs/best_design.yaml"
keys "$tmp/out.json"
expect_exit 0 design --generations 2 --population 8 --restarts 0 -n 2 -t 5 --samples 2 -q -j 1
check "$tmp/out.json" 'assert d["elapsed_s"] >= 0 and "seconds" not in d'
keys "$tmp/out.json"
echo "cdhd workspace CLI: ok"
