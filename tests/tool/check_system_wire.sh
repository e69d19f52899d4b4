#!/bin/bash
# The two wire faults in the whole system (cdhd-launch with deploy/system/system.yaml and
# deploy/system/faults_wire.yaml): a second writer as source 1 (the echo's id) during the first
# press, then a flood of random source ids during the second, each a process of the plan's own
# (action: process, cdhd-wire-fault). Asserted from the report:
#  - cdhd-launch exits 0: every check of the run passed (streams, force steps, cables in
#    range, each process ran its window), no crash anywhere;
#  - the master counted the duplicate's samples as competing on source 1 and named its writer,
#    and refused the flood's ids before they reached the reader (refused_unknown_instances).
#
#   check_system_wire.sh BUILD_DIR SOURCE_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
domain=$((80 + $$ % 60))
"$BUILD/master/cdhd-launch" --system "$SRC/deploy/system/system.yaml" \
  --plan "$SRC/deploy/system/faults_wire.yaml" --report-dir "$WORK/wire" --domain "$domain" \
  --quiet --no-fifo >"$WORK/wire.out" 2>&1
rc=$?
sed -n '/^faults/,/^checks/p' "$WORK/wire/report.txt" 2>/dev/null
grep "FAIL\]" "$WORK/wire/report.txt" 2>/dev/null
PYTHONPATH="$SRC/tests/tool" python3 - "$WORK/wire/report.json" "$rc" <<'PY'
import json, sys
from report_checks import done, need
report, rc = json.load(open(sys.argv[1])), int(sys.argv[2])
need(rc == 0, "cdhd-launch exit 0 (every check passed; exit %d)" % rc)
procs = {p["name"]: p for p in report.get("processes", [])}
need(set(procs) == {"duplicate", "flood"}, "both wire faults ran (%s)" % sorted(procs))
runs = report["nodes"]["master"]["summaries"]
master = runs[-1] if runs else {}
src1 = [s for s in master.get("sources", []) if s.get("id") == 1]
competing = src1[0].get("competing", 0) if src1 else 0
need(competing > 0, "the master counted the second writer's samples on source 1 (%d)" % competing)
named = [w for w in master.get("competing_writers", []) if w.get("source_id") == 1]
need(len(named) > 0, "the master named the second writer of source 1 (%s)" % named)
refused = master.get("refused_unknown_instances", 0)
need(refused > 0, "the master refused the flood's source ids (%d samples)" % refused)
done()
PY
