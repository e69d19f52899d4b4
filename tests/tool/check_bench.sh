#!/bin/bash
# cdhd-bench end to end: ~3 s over each path (echo, env, mapper -> robot) at 1 kHz on
# loopback with the ddsperf floor; the summary and the CSVs exist, parse, hold finite
# numbers and consistent counts (sent >= received, lost = sent - received, per-second rows
# add up to the totals, percentiles ordered); every path answered. --help / --version run
# nothing; bad options are refused naming the option. Load-independent: no latency bound.
#
#   check_bench.sh PATH_TO_CDHD_BENCH
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
bench=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() {
  echo "FAIL: $*"
  exit 1
}

# --help and --version: exit 0, print, start nothing, create nothing.
out=$(timeout 10 "$bench" --help --out "$tmp/help-out" 2>&1) || fail "--help exit code $?"
echo "$out" | grep -q -- "--rate" || fail "--help does not list --rate"
echo "$out" | grep -q -- "--paths" || fail "--help does not list --paths"
[ ! -e "$tmp/help-out" ] || fail "--help created the output directory"
ver=$(timeout 10 "$bench" --version 2>&1) || fail "--version exit code $?"
echo "$ver" | grep -q "^cdhd-bench " || fail "--version printed: $ver"
echo "ok   --help, --version"

# Bad options: refused, naming the option, before anything starts.
refuse() {
  option=$1
  shift
  out=$(timeout 10 "$bench" --out "$tmp/bad-out" "$@" 2>&1)
  rc=$?
  [ "$rc" != 0 ] || fail "$* accepted"
  [ "$rc" != 124 ] || fail "$* still running after 10 s"
  echo "$out" | grep -q -- "$option" || fail "$*: the error does not name $option: $out"
  [ ! -e "$tmp/bad-out" ] || fail "$*: created the output directory"
  echo "ok   $* refused"
}
refuse --rate --rate 500
refuse --rate --rate nan
refuse --duration --duration 0
refuse --paths --paths echo,bogus
refuse --mode --mode fast
refuse --handoff-depth --handoff-depth 100000

# The run: each path ~3 s at 1 kHz; a domain of its own for our participants and ddsperf.
dom=$((100 + $$ % 60))
dom2=$((170 + $$ % 60))
start=$(date +%s)
timeout 100 "$bench" --rate 1000 --duration 3 --warmup 0.5 --paths echo,env,mapper \
  --profile cdhd.participant.loopback.udp --domain "$dom" --ddsperf-domain "$dom2" \
  --out "$tmp/out" >"$tmp/bench.log" 2>&1
rc=$?
cat "$tmp/bench.log"
echo "(run took $(($(date +%s) - start)) s)"
[ "$rc" = 0 ] || fail "cdhd-bench exit code $rc"

python3 - "$tmp/out" <<'EOF' || fail "summary / CSV checks"
import csv, json, math, os, sys
d = sys.argv[1]
errors = []
def check(cond, what):
    if not cond:
        errors.append(what)
def finite(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
def walk(x, where):  # every number in the summary is finite
    if isinstance(x, dict):
        for k, v in x.items():
            walk(v, where + "." + k)
    elif isinstance(x, list):
        for i, v in enumerate(x):
            walk(v, "%s[%d]" % (where, i))
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        check(math.isfinite(x), "non-finite " + where)

with open(os.path.join(d, "summary.json")) as f:
    s = json.load(f)
walk(s, "summary")
check(s["tool"] == "cdhd-bench", "tool")
for key in ("version", "machine", "load", "settings", "paths", "ddsperf", "goals"):
    check(key in s, "summary has " + key)
check(s["settings"]["rate_hz"] == 1000, "settings.rate_hz")
check(s["settings"]["mode"] == "post" and s["settings"]["handoff_depth"] == 32,
      "post mode hands off like the master (depth 32): %s" % s["settings"])
check([p["name"] for p in s["paths"]] == ["echo", "env", "mapper"], "the three paths in order")
order = ["min", "p50", "p90", "p99", "p99_9", "max"]
for p in s["paths"]:
    n = p["name"]
    sent, rec, lost = p["sent"], p["received"], p["lost"]
    check(sent == 3000, "%s: sent %d, 3 s at 1 kHz" % (n, sent))
    check(0 < rec <= sent, "%s: 0 < received %d <= sent %d" % (n, rec, sent))
    check(lost == sent - rec, "%s: lost = sent - received" % n)
    lat = p["latency_us"]
    check(lat["count"] == rec, "%s: latency count = received" % n)
    vals = [lat[k] for k in order]
    check(all(finite(v) for v in vals), "%s: finite percentiles" % n)
    check(vals == sorted(vals), "%s: percentiles ordered %s" % (n, vals))
    check(lat["min"] > 0, "%s: latency > 0" % n)
    check(lat["min"] <= lat["mean"] <= lat["max"], "%s: mean within [min, max]" % n)
    dr = p["dropped_before_sending"]
    check(0 <= dr["count"] <= dr["posted"], "%s: dropped before sending <= posted" % n)
    check(dr["posted"] >= sent, "%s: posted %d >= measured sent" % (n, dr["posted"]))
    check(p["processes"] and all(x["exit_code"] == 0 for x in p["processes"]),
          "%s: far-end processes exited 0 on SIGTERM: %s" % (n, p["processes"]))
    rows = list(csv.DictReader(open(os.path.join(d, p["csv"]))))
    check(len(rows) == 3, "%s: 3 per-second rows, got %d" % (n, len(rows)))
    check(sum(int(r["sent"]) for r in rows) == sent, "%s: rows add up to sent" % n)
    check(sum(int(r["received"]) for r in rows) == rec, "%s: rows add up to received" % n)
    for r in rows:
        check(int(r["lost"]) == int(r["sent"]) - int(r["received"]), "%s: row lost" % n)
        if int(r["received"]) > 0:
            v = [float(r[k]) for k in ("min_us", "p50_us", "p99_us", "p99_9_us", "max_us")]
            check(all(math.isfinite(x) for x in v) and v == sorted(v),
                  "%s: row %s percentiles finite and ordered" % (n, r["t_s"]))
            check(v[0] <= float(r["mean_us"]) <= v[-1], "%s: row mean" % n)
    samples = list(csv.DictReader(open(os.path.join(d, p["samples_csv"]))))
    check(len(samples) == rec, "%s: one sample row per received pose" % n)
    seqs = [int(r["seq"]) for r in samples]
    check(seqs == sorted(set(seqs)), "%s: each pose received once" % n)
    answered = p["first_hop_latency_us"]["count"] if n == "mapper" else rec
    if n == "mapper":
        hop = p["first_hop_latency_us"]
        check(hop["count"] > 0, "mapper: its answers name our poses")
    # The stages of the first answer naming each pose: one set per answered pose that the
    # bench's writer and the far end both stamped; each stage's percentiles ordered.
    st = p["stages_us"]
    for k in ("handoff", "out_and_far_end", "back"):
        c = st[k]["count"]
        check(0 < c <= answered, "%s: %s stage count %d in (0, %d]" % (n, k, c, answered))
        v = [st[k][q] for q in order]
        check(all(finite(x) for x in v) and v == sorted(v), "%s: %s stage ordered %s" % (n, k, v))
    check(st["handoff"]["count"] == st["back"]["count"], "%s: stage counts agree" % n)
    check(p["floor_round_trips"] == (2 if n == "mapper" else 1), "%s: floor round trips" % n)
    if s["goals"]["evaluated"]:
        r = p["ratio_to_ddsperf"]
        check(finite(r["p50"]) and r["p50"] > 0 and finite(r["p99"]) and r["p99"] > 0,
              "%s: ratios finite and > 0" % n)
        # The path's floor is floor_round_trips ddsperf round trips; the goals are on it.
        rp, k = p["ratio_to_path_floor"], p["floor_round_trips"]
        for q in ("p50", "p99"):
            check(abs(rp[q] * k - r[q]) <= 1e-9 * max(1.0, r[q]),
                  "%s: ratio to the path floor x %d = ratio to ddsperf (%s)" % (n, k, q))
            check(abs(p["path_floor_us"][q] - k * s["ddsperf"]["round_trip_us"][q]) <= 1e-6,
                  "%s: path floor = %d ddsperf round trips (%s)" % (n, k, q))
        check(p["goals"]["p50_ratio"]["met"] == (rec > 0 and rp["p50"] <= 1.5), "%s: p50 goal on the path floor" % n)
        check(p["goals"]["p99_ratio"]["met"] == (rec > 0 and rp["p99"] <= 2.0), "%s: p99 goal on the path floor" % n)
        check(isinstance(p["goals"]["p50_ratio"]["met"], bool), "%s: goal met/missed" % n)
f = s["ddsperf"]
check(f["ok"], "ddsperf floor measured: %s" % f.get("error"))
if f["ok"]:
    rt = f["round_trip_us"]
    check(0 < rt["p50"] <= rt["p99"] <= rt["max"], "ddsperf percentiles ordered")
    check(f["payload_bytes"] == s["settings"]["pose_bytes"], "ddsperf payload = pose size")
check(s["goals"]["evaluated"] == f["ok"], "goals evaluated with the floor")
for e in errors:
    print("  " + e)
sys.exit(1 if errors else 0)
EOF
echo "ok   summary.json and CSVs consistent"

# The picture script on the CSVs (when matplotlib is installed).
if python3 -c 'import matplotlib' 2>/dev/null; then
  python3 "$(dirname "$0")/../../deploy/tools/plot_bench.py" --dir "$tmp/out" --out "$tmp/b.png" ||
    fail "plot_bench.py"
  [ -s "$tmp/b.png" ] || fail "no PNG written"
  echo "ok   plot_bench.py wrote a PNG"
fi
echo "PASS"
