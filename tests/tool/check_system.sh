#!/bin/bash
# The whole system (cdhd-launch with deploy/system/system.yaml) for its full scripted session
# (at least 10 s) on loopback DDS, asserting the final report:
#  - every node ran, stopped cleanly on SIGTERM and wrote its summary; the restarted source
#    came back;
#  - every stream met its deadline and loss budget, every source path has a round trip;
#  - the forces stayed in the envelopes during contact; no force step (also when the source
#    stopped and came back): the master's largest change between two cycles;
#  - every cable in [t_min, t_max] over every cycle (the master's extremes);
#  - no Fast DDS shared-memory segment left behind; cdhd-launch exits 0 exactly when every
#    check passed.
# Ctrl-C (SIGINT) mid-session stops every node cleanly (exit 130, the report written). Then
# that the checks can fail: a short run with an impossible round-trip budget and a
# zero force-step budget exits 4 (a budget missed) naming them (the deprecated --no-restart
# still works and warns), and a bad system file exits 2 naming the field.
#
#   check_system.sh BUILD_DIR SOURCE_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
launch="$BUILD/master/cdhd-launch"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
# One domain per run of this test (other DDS tests use 42, 70, ...).
domain=$((150 + $$ % 70))
fail=0
check() { # check DESCRIPTION COMMAND...
  if "${@:2}"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi
}

"$launch" --help | grep -q -- "--system" || { echo "FAIL --help"; exit 1; }

# 1. The full session.
"$launch" --system "$SRC/deploy/system/system.yaml" --report-dir "$WORK/full" \
  --domain "$domain" --quiet >"$WORK/full.out" 2>&1
rc=$?
tail -n 60 "$WORK/full.out"
check "cdhd-launch ran (exit $rc, 0: every budget met)" [ "$rc" -eq 0 ]
check "report written" test -s "$WORK/full/report.json"
python3 - "$WORK/full/report.json" "$rc" <<'EOF' || fail=1
import json, sys
r = json.load(open(sys.argv[1]))
rc = int(sys.argv[2])
bad = []
def need(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        bad.append(what)

need(r["system"]["elapsed_s"] >= 10, "ran at least 10 s (%.1f s)" % r["system"]["elapsed_s"])
need(r["ok"] == (rc == 0), "exit code agrees with the report")
need(all(c["ok"] for c in r["checks"]), "every check of the report passed: " +
     ", ".join(c["check"] for c in r["checks"] if not c["ok"]))
# Every node ran, stopped with 0 and wrote its summary.
for name, n in r["nodes"].items():
    need(n["runs"] >= 1 and n["exit_codes"] and all(c == 0 for c in n["exit_codes"]),
         "%s stopped cleanly (%s)" % (name, n["exit_codes"]))
    need(all("error" not in s for s in n["summaries"]), "%s summary read" % name)
# The restarted source (system.yaml's one term fault): two runs, back at full weight.
fs = r.get("faults", [])
need(len(fs) == 1 and fs[0]["action"] == "term" and fs[0]["back"], "the restarted source came back")
if fs:
    need(r["nodes"][fs[0]["node"]]["runs"] == 2, "%s ran twice" % fs[0]["node"])
# Streams: within budget, and they carried samples.
need(len(r["streams"]) >= 2, "streams accounted (%d)" % len(r["streams"]))
for s in r["streams"]:
    need(s["samples"] > 0, "%s carried samples (%d)" % (s["stream"], s["samples"]))
# Paths: every source answered, the round trips are positive and ordered.
need(len(r["paths"]) >= 1, "round-trip paths reported (%d)" % len(r["paths"]))
for p in r["paths"]:
    need(p["count"] > 1000 and 0 < p["p50_us"] <= p["p99_us"] <= p["max_us"],
         "%s: n=%d p50 %.0f <= p99 %.0f <= max %.0f us" %
         (p["path"], p["count"], p["p50_us"], p["p99_us"], p["max_us"]))
# Master: cables in [t_min, t_max] on every cycle, no force step, a force was rendered.
m = r["nodes"]["master"]["summaries"][-1]
x = m["extremes"]
need(x["t_min_n"] > 0 and x["t_max_n"] > x["t_min_n"], "t_min / t_max known")
need(x["distributed_cycles"] > 0.5 * m["cycles"],
     "tensions distributed on most cycles (%d of %d)" % (x["distributed_cycles"], m["cycles"]))
for k in ("motor_tension_min_n", "tension_min_n"):
    need(x[k] >= x["t_min_n"] - 1e-6, "%s %.3f >= t_min %.3f" % (k, x[k], x["t_min_n"]))
for k in ("motor_tension_max_n", "tension_max_n"):
    need(x[k] <= x["t_max_n"] + 1e-6, "%s %.3f <= t_max %.3f" % (k, x[k], x["t_max_n"]))
need(x["max_force_n"] > 0.2, "a force was rendered (max %.2f N)" % x["max_force_n"])
need(x["max_force_step_n"] <= 3.0, "no force step: largest change %.3f N" % x["max_force_step_n"])
need(any(c["check"].startswith("master ENABLED") and c["ok"] for c in r["checks"]), "master ENABLED until the stop")
# Contact: every envelope saw samples in its window, inside its range.
need(len(r["envelopes"]) >= 1, "force envelopes checked (%d)" % len(r["envelopes"]))
for e in r["envelopes"]:
    need(e["samples"] > 0 and e["min"] <= e["seen_min"] and e["seen_max"] <= e["max"],
         "%s %s in [%.3f, %.3f] during %.1f-%.1f s: seen [%.3f, %.3f] (%d samples)" %
         (e["node"], e["quantity"], e["min"], e["max"], e["from_s"], e["to_s"], e["seen_min"],
          e["seen_max"], e["samples"]))
# Contact made force: the envelopes of the presses ask for a positive minimum.
need(any(e["quantity"] == "force" and e["min"] > 0 for e in r["envelopes"]),
     "an envelope asks for contact force")
need(any(e["quantity"] == "grasp" and e["min"] > 0 for e in r["envelopes"]),
     "an envelope asks for a grasp moment (the pinch)")
need(r["shm_segments_left"] == [], "no shared-memory segment left")
need(len(r["lines"]) >= 10, "one line per second (%d)" % len(r["lines"]))
sys.exit(1 if bad else 0)
EOF

# 2. The checks can fail: an impossible round-trip budget and no force change allowed.
cp -r "$SRC/deploy/system" "$WORK/sys"
cp -r "$SRC/deploy/scenes" "$WORK/scenes"  # the scene's meshes (../scenes/*.obj)
sed -i -e 's/^duration_s:.*/duration_s: 4/' -e 's/rtt_p99_us:.*/rtt_p99_us: 1/' \
  -e 's/max_force_step_n:.*/max_force_step_n: 0.0/' "$WORK/sys/system.yaml"
"$launch" --system "$WORK/sys/system.yaml" --report-dir "$WORK/tight" --domain "$domain" \
  --no-restart --quiet >"$WORK/tight.out" 2>&1
rc=$?
check "an impossible budget fails the run with 4, a budget missed (exit $rc)" [ "$rc" -eq 4 ]
check "the deprecated --no-restart works and warns" grep -q -- "--no-restart is deprecated" \
  "$WORK/tight.out"
check "the report names the round-trip budget" grep -q "FAIL\] .*round trip p99 within budget" \
  "$WORK/tight/report.txt"
check "the report names the force-step budget" grep -q "FAIL\] no force step" \
  "$WORK/tight/report.txt"

# 3. Ctrl-C: SIGINT to cdhd-launch mid-session stops every process cleanly (each exits 0),
#    the report is still written, and the exit status says interrupted (130).
"$launch" --system "$SRC/deploy/system/system.yaml" --report-dir "$WORK/int" --domain "$domain" \
  --no-faults --quiet >"$WORK/int.out" 2>&1 &
lpid=$!
for _ in $(seq 1 300); do
  grep -q "status received" "$WORK/int.out" 2>/dev/null && break
  sleep 0.1
done
sleep 2
kill -INT "$lpid"
wait "$lpid"
rc=$?
check "Ctrl-C: cdhd-launch exits 130 (exit $rc)" [ "$rc" -eq 130 ]
left=$(pgrep -f "summary-file $WORK/int/" || true)
check "Ctrl-C: no node of the run left (${left:-none})" [ -z "$left" ]
python3 - "$WORK/int/report.json" <<'EOF2' || fail=1
import json, sys
r = json.load(open(sys.argv[1]))
ok = r["system"]["interrupted"] and all(
    n["exit_codes"] and all(c == 0 for c in n["exit_codes"]) for n in r["nodes"].values())
print(("ok   " if ok else "FAIL ") + "Ctrl-C: report written, every node exited 0: " +
      ", ".join("%s %s" % (k, n["exit_codes"]) for k, n in r["nodes"].items()))
sys.exit(0 if ok else 1)
EOF2

# 4. A bad system file: exit 2, the field named.
sed -e 's/^  domain: .*/  domain: 999/' "$SRC/deploy/system/system.yaml" >"$WORK/bad.yaml"
"$launch" --system "$WORK/bad.yaml" --report-dir "$WORK/bad" >"$WORK/bad.out" 2>&1
rc=$?
check "a bad system file is refused (exit $rc)" [ "$rc" -eq 2 ]
check "the error names dds.domain" grep -q "dds.domain" "$WORK/bad.out"
exit $fail
