#!/usr/bin/env bash
# cdhd-master says whether its run worked (docs/master.md "Summary and verdict"):
#  - the summary's figures are present and consistent (min <= mean <= max of the rendered
#    |F|, |M| and grasp moment; the commanded tension range inside [t_min, t_max]; the scaled
#    share in [0, 1]; the verdict lists its checks) and the run exits 0;
#  - a config with an impossible budget (jitter p99 <= 0 us) exits 4 naming the budget;
#  - warnings: never enabled; a force source with a source id not in the config; nothing
#    matched within 3 s, with the device name and domain in the hint;
#  - wrong units: cdhd-echo --anchor in mm, cdhd model --pose / --lengths in metres.
# Usage: check_master_summary.sh BUILD_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -uo pipefail
BUILD=$1
master=$BUILD/master/cdhd-master
echo_bin=$BUILD/remote/cdhd-echo
cdhd=$BUILD/device/cdhd
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
domain=$((100 + $$ % 100))
device=summary$$

# 1. A loop-only run, enabled: fields and invariants; exit 0; never-enabled warning absent.
#    Timing budgets no load can miss (every cycle may overrun; a p99 jitter of 1 s), so that
#    the verdict lists them.
printf 'budgets:\n  max_overrun_fraction: 1\n  max_jitter_p99_us: 1000000\n' >"$tmp/loose.yaml"
timeout 60 "$master" --config "$tmp/loose.yaml" --no-dds --duration 1.5 --priority 0 --enable \
  --summary-file "$tmp/ok.json" \
  >"$tmp/ok.log" 2>&1 || { cat "$tmp/ok.log"; fail "cdhd-master --no-dds --enable exited $?"; }
/usr/bin/python3 - "$tmp/ok.json" <<'PY' || { cat "$tmp/ok.log"; fail "summary fields"; }
import json, sys
d = json.load(open(sys.argv[1]))
r = d["rendered"]
for k in ("force_n", "moment_nm", "grasp_moment_nm"):
    x = r[k]
    assert x["min"] <= x["mean"] <= x["max"], (k, x)
assert r["force_n"]["min"] >= 0 and r["moment_nm"]["min"] >= 0, r
assert 0 < r["rendered_cycles"] <= r["enabled_cycles"] <= d["cycles"], r
assert 0.0 <= r["scaled_share"] <= 1.0, r
assert r["scaled_cycles"] <= r["rendered_cycles"], r
t = d["tension_range_n"]
assert t["t_min"] <= t["min"] <= t["max"] <= t["t_max"], t
assert t["t_min"] < t["t_max"], t
assert d["ended_by"] == "duration elapsed", d["ended_by"]
v = d["verdict"]
assert v["ok"] is True and v["missed"] == [], v
budgets = {c["budget"] for c in v["checks"]}
assert "budgets.max_jitter_p99_us" in budgets and "budgets.max_overrun_fraction" in budgets, budgets
assert all(c["ok"] == (c["value"] <= c["limit"]) for c in v["checks"]), v["checks"]
assert not [w for w in d["warnings"] if "without ever being enabled" in w], d["warnings"]
PY
grep -q "summary: verdict: every budget met" "$tmp/ok.log" || fail "no verdict line in the log"

# 2. An impossible budget: exit 4, the budget named in the log and in the JSON.
printf 'budgets:\n  max_jitter_p99_us: 0\n' >"$tmp/tight.yaml"
timeout 60 "$master" --config "$tmp/tight.yaml" --no-dds --duration 0.5 --priority 0 \
  --summary-file "$tmp/tight.json" >"$tmp/tight.log" 2>&1
rc=$?
[ "$rc" = 4 ] || { cat "$tmp/tight.log"; fail "a missed budget exited $rc, not 4"; }
grep -q "budget missed: period jitter p99 .* over budgets.max_jitter_p99_us 0 us" "$tmp/tight.log" ||
  { cat "$tmp/tight.log"; fail "the missed budget is not named in the log"; }
/usr/bin/python3 - "$tmp/tight.json" <<'PY' || fail "the missed budget is not in the JSON verdict"
import json, sys
v = json.load(open(sys.argv[1]))["verdict"]
assert v["ok"] is False, v
assert any("budgets.max_jitter_p99_us" in m for m in v["missed"]), v["missed"]
PY
help=$("$master" --help); grep -q "4 a budget" <<<"$help" || fail "--help does not document exit code 4"

# 3. Never enabled (loop only).
timeout 60 "$master" --no-dds --duration 0.5 --priority 0 --summary-file "$tmp/off.json" \
  >"$tmp/off.log" 2>&1 || fail "never-enabled run exited $?"
grep -q "without ever being enabled" "$tmp/off.log" || fail "no never-enabled warning"

# 3b. Ended by a signal: the summary says so, not "duration elapsed"; exit 0.
"$master" --no-dds --priority 0 --enable --summary-file "$tmp/sig.json" >"$tmp/sig.log" 2>&1 &
mpid=$!
sleep 1.5
kill -TERM "$mpid"
wait "$mpid"
rc=$?
[ "$rc" = 0 ] || { cat "$tmp/sig.log"; fail "SIGTERM run exited $rc"; }
/usr/bin/python3 - "$tmp/sig.json" <<'PY' || { cat "$tmp/sig.log"; fail "ended_by after SIGTERM"; }
import json, sys
d = json.load(open(sys.argv[1]))
assert d["ended_by"] == "SIGTERM", d["ended_by"]
PY
grep -q "run ended: SIGTERM; final state DISABLED (last transition: the run ended (SIGTERM))" \
  "$tmp/sig.log" || { cat "$tmp/sig.log"; fail "the final-state line does not say SIGTERM"; }

# 4. Nothing matched: DDS on its own domain and device name, no peer. The warning comes after
#    3 s and names the device name and the domain; the summary says it again.
timeout 60 "$master" --device-name "${device}n" --domain "$domain" --duration 4.5 --priority 0 \
  --summary-file "$tmp/none.json" >"$tmp/none.log" 2>&1 || { cat "$tmp/none.log"; fail "no-peer run exited $?"; }
grep -q "nothing matched within 3 s.*${device}n/measured_cp.*device name '${device}n'.*domain $domain" \
  "$tmp/none.log" || { cat "$tmp/none.log"; fail "no nothing-matched hint"; }
/usr/bin/python3 - "$tmp/none.json" <<'PY' || fail "no nothing-matched warning in the summary"
import json, sys
d = json.load(open(sys.argv[1]))
assert [w for w in d["warnings"] if w.startswith("nothing matched during the run")], d["warnings"]
PY

# 5. A source whose id is not configured (99): matched, answered, ignored, and said so. The
#    nothing-matched warning must not appear (the echo matched).
"$echo_bin" --device-name "$device" --domain "$domain" --source-id 99 --stiffness 50 --duration 30 \
  >"$tmp/echo.log" 2>&1 &
pids+=($!)
timeout 60 "$master" --device-name "$device" --domain "$domain" --duration 4 --priority 0 \
  --summary-file "$tmp/unk.json" >"$tmp/unk.log" 2>&1 || { cat "$tmp/unk.log"; fail "unconfigured-source run exited $?"; }
/usr/bin/python3 - "$tmp/unk.json" <<'PY' || { cat "$tmp/unk.log"; fail "no unconfigured-source warning"; }
import json, sys
d = json.load(open(sys.argv[1]))
assert [w for w in d["warnings"] if "source id(s) 99 not in the config" in w], d["warnings"]
assert not [w for w in d["warnings"] if w.startswith("nothing matched")], d["warnings"]
assert 99 in d["unknown_sources"]["ids"], d["unknown_sources"]
assert all(s["id"] != 99 for s in d["sources"]), "an unconfigured source is listed"
assert not [t for t in d["topics"] if "[99]" in t["topic"]], "an unconfigured topic slot is listed"
out = [t for t in d["topics"] if t["direction"] == "out"]
inp = [t for t in d["topics"] if t["direction"] == "in"]
assert out and inp, d["topics"]
for t in out:
    assert "superseded_before_sending" in t and "lost_on_wire" not in t, t
    assert t["sent"] + t["superseded_before_sending"] + t["write_failures"] <= t["posted"], t
for t in inp:
    assert "lost_on_wire" in t and "superseded_before_sending" not in t, t
PY
grep -q "source id 99 (not configured)" "$tmp/unk.log" || fail "no run-time unconfigured-source warning"
kill -TERM "${pids[0]}" 2>/dev/null
wait "${pids[0]}" 2>/dev/null
pids=()

# 6. Wrong units: an anchor in mm at the SI CLI; metres at the model tool (mm).
timeout 30 "$echo_bin" --device-name "${device}u" --domain "$domain" --anchor 0,-40,-10 --duration 0.3 \
  >"$tmp/unit.log" 2>&1 || fail "cdhd-echo --anchor 0,-40,-10 exited $?"
grep -q "warn.*--anchor 0,-40,-10 is in metres.*did you give millimetres" "$tmp/unit.log" ||
  { cat "$tmp/unit.log"; fail "no wrong-unit warning for --anchor in mm"; }
timeout 30 "$echo_bin" --device-name "${device}u" --domain "$domain" --anchor 0,-0.04,-0.01 --duration 0.3 \
  >"$tmp/unit_ok.log" 2>&1 || fail "cdhd-echo --anchor 0,-0.04,-0.01 exited $?"
! grep -q "did you give" "$tmp/unit_ok.log" || fail "a plausible anchor in m was warned about"
"$cdhd" model --pose 0,-0.04,-0.01,0,0,0,27.5 >/dev/null 2>"$tmp/model.err"
grep -q "warning: --pose x,y,z 0,-0.04,-0.01 is in millimetres.*did you give metres" "$tmp/model.err" ||
  { cat "$tmp/model.err"; fail "no wrong-unit warning for a pose in metres"; }
"$cdhd" model --pose 0,-40,-10,0,0,0,27.5 >/dev/null 2>"$tmp/model_ok.err"
! grep -q "did you give" "$tmp/model_ok.err" || fail "a plausible pose in mm was warned about"
"$cdhd" model --lengths 0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3 >/dev/null 2>"$tmp/len.err"
grep -q "warning: --lengths .* is in millimetres" "$tmp/len.err" ||
  { cat "$tmp/len.err"; fail "no wrong-unit warning for lengths in metres"; }
echo "ok: summary figures and verdict, exit 4 on a missed budget, warnings (never enabled, unconfigured source, nothing matched), wrong-unit warnings"
