#!/bin/bash
# Packet loss (cdhd-launch --plan deploy/system/loss.yaml --test-drop-percent N): every
# node's participant drops N % of its outgoing DDS data messages (Fast DDS's test UDPv4
# transport, test only), for N = 1, 10, 30 (--long: also 50). Asserted from each report:
#  - cdhd-launch exits 0 under the plan's relaxed budgets (still able to fail: a force step,
#    a cable out of range, a source answering too few poses);
#  - the master loop kept its rate: cycles over the session >= 0.8 x rate x duration, no stall;
#  - forces continuous: the largest rendered change between two cycles within the budget, and
#    no source dipped below full weight for more than 5 % of the cycles (the hold policy);
#  - the losses are counted per topic: each servo_cf source loses at least a quarter of N %
#    (the drop is deterministic) and, like every node's inputs, at most 3 N % + 5 %.
#
#   check_system_loss.sh BUILD_DIR SOURCE_DIR [--long]
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
percents="1 10 30"
[ "${3:-}" = --long ] || [ -n "${CDHD_LONG_TESTS:-}" ] && percents="1 10 30 50"
launch="$BUILD/master/cdhd-launch"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
domain=$((10 + $$ % 30))
fail=0
"$launch" --help | grep -q -- "--test-drop-percent" || { echo "FAIL --help"; exit 1; }
for p in $percents; do
  "$launch" --system "$SRC/deploy/system/system.yaml" --plan "$SRC/deploy/system/loss.yaml" \
    --test-drop-percent "$p" --report-dir "$WORK/loss$p" --domain "$domain" --quiet \
    >"$WORK/loss$p.out" 2>&1
  rc=$?
  sed -n '/^topics/,/^checks/p' "$WORK/loss$p/report.txt" 2>/dev/null
  grep "FAIL\]" "$WORK/loss$p/report.txt" 2>/dev/null
  grep -q "TEST ONLY" "$WORK/loss$p/master.log" || { echo "FAIL $p %: no test-transport warning in the master's log"; fail=1; }
  python3 - "$WORK/loss$p/report.json" "$rc" "$p" <<'PY' || fail=1
import json, sys
r = json.load(open(sys.argv[1])); rc = int(sys.argv[2]); p = float(sys.argv[3]) / 100
bad = []
def need(c, w):
    print(("ok   " if c else "FAIL ") + "%g %%: " % (100 * p) + w)
    if not c: bad.append(w)
need(rc == 0, "cdhd-launch exit 0 under the relaxed budgets (exit %d)" % rc)
need(r["test_drop_percent"] == round(100 * p), "the run dropped %d %%" % r["test_drop_percent"])
m = r["nodes"]["master"]["summaries"][-1]
rate = m.get("rate_hz", 1000.0)
need(m["cycles"] >= 0.8 * rate * r["system"]["elapsed_s"] and m.get("stalls", 0) == 0,
     "the loop kept its rate: %d cycles in %.1f s, stalls %d" %
     (m["cycles"], r["system"]["elapsed_s"], m.get("stalls", 0)))
need(m["extremes"]["max_force_step_n"] <= 3.0,
     "forces continuous: largest change between two cycles %.3f N" %
     m["extremes"]["max_force_step_n"])
for s in m["sources"]:
    dips = s.get("dip_cycles", 0)
    need(dips <= 0.05 * m["cycles"], "source %d held through the losses: %d dip cycles" %
         (s["id"], dips))
for t in r["topics"]:
    f = t["lost_fraction"]
    upper = 3 * p + 0.05
    if "servo_cf" in t["topic"]:
        need(t["received"] > 0 and 0.25 * p <= f <= upper,
             "%s: received %d lost %d (%.3f) in [%.3f, %.3f]" %
             (t["topic"], t["received"], t["lost"], f, 0.25 * p, upper))
    else:
        need(t["received"] > 0 and f <= upper, "%s: received %d lost %d (%.3f) <= %.3f" %
             (t["topic"], t["received"], t["lost"], f, upper))
sys.exit(1 if bad else 0)
PY
done
exit $fail
