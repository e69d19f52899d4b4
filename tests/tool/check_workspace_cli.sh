#!/usr/bin/env bash
# `cdhd workspace` end to end: every output names its criterion and wrench definition, a
# centre outside the workspace warns and exits 2 (volume, boundaries, report), and the
# comparison criterion paper-active-only is only used when asked for.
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

# Table I (docs/model.md §7 reading): the centre is outside under the physical criterion.
expect_exit 2 workspace report -c "$configs/table1.yaml" -o "$tmp/report" --no-pictures -n 4 -t 2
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
expect_exit 2 workspace volume -c "$configs/table1.yaml" -n 4 -t 2
grep -q "warning: the centre" "$tmp/err" || { echo "volume: no warning" >&2; exit 1; }
check "$tmp/out.json" 'assert d["status"] == "centre-outside" and d["volume"]["volume_mm3"] == 0'
expect_exit 2 workspace boundaries -c "$configs/table1.yaml"
check "$tmp/out.json" 'assert d["status"] == "centre-outside" and not d["centre_inside"]'

# The comparison criterion, asked for by name: Table I's centre pose is inside it.
expect_exit 0 workspace boundaries -c "$configs/table1.yaml" --criterion paper-active-only
check "$tmp/out.json" '
assert d["status"] == "ok" and d["criterion"] == "paper-active-only" and d["centre_inside"]
assert d["x_mm"]["lower"] < 0 < d["x_mm"]["upper"]
'

# A design whose centre is inside: report exits 0 and writes everything.
expect_exit 0 workspace report -c "$configs/best_design.yaml" -o "$tmp/best" --no-pictures -n 4 -t 2
check "$tmp/best/summary.json" '
assert d["status"] == "ok" and d["criterion"] == "physical" and "warnings" not in d
assert d["useful"]["centre_inside"] and d["useful"]["volume_mm3"] > 0
assert d["central_boundaries"]["centre_inside"]
'
for f in useful.csv useful.ply translational.csv translational.ply; do
  [ -s "$tmp/best/$f" ] || { echo "report: $f missing" >&2; exit 1; }
done
for sub in corners box; do
  expect_exit 0 workspace "$sub" -c "$configs/best_design.yaml"
  check "$tmp/out.json" 'assert d["status"] == "ok" and d["criterion"] == "physical" and len(d["centre_mm"]) == 3'
done
echo "cdhd workspace CLI: ok"
