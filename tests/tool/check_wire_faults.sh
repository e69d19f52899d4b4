#!/bin/bash
# A hostile or duplicated writer of <dev>/servo_cf, from outside (docs/dds.md, "A hostile
# or duplicated writer"): cdhd-master (simulated device) renders cdhd-echo (source 1) while
# cdhd-wire-fault writes beside it.
#
#   check_wire_faults.sh BUILD_DIR SOURCE_DIR flood|duplicate|duplicate-secure
#
#   flood             random source ids as fast as one process goes for CDHD_FLOOD_S (60)
#                     s: the master's VmRSS (/proc/PID/status) after the flood is within
#                     CDHD_FLOOD_RSS_MB (10) MB of before it, the loop kept its rate (cycles
#                     within 2 % of rate x time, overruns under 1 %), the echo was still
#                     rendered at full weight, and the refused samples are counted;
#   duplicate         a second writer as source 1 (another force) for 3 s while the echo
#                     renders: no rendered force step between cycles beyond what the fade
#                     allows (max_force * period / fade_out, with a margin for the spring's
#                     own change), the writer named in the summary (competing_writers, a
#                     warning), the source's loss counters sane (no restart, no loss from the
#                     second writer's sequence), the echo back at full weight after it;
#   duplicate-secure  the same under DDS Security, the second writer an authorised force
#                     source of another identity (node "other", role env), the master's
#                     source 1 bound to the echo's identity (sources[].identity: echo): the
#                     second writer is refused as unauthorised and counted, named in the
#                     summary, and the echo renders on untouched (no fade, no dip).
# Environment: CDHD_WIRE_DOMAIN (base 140).
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
MODE=$3
. "$(dirname "$0")/dds_session_lib.sh"
fault=$BUILD/remote/cdhd-wire-fault
profile=cdhd.participant.loopback.udp
domain=$((${CDHD_WIRE_DOMAIN:-140} + $$ % 50))
device=wire$$
WORK=$(mktemp -d)
FAULT_PID=
cleanup() {
  kill -KILL ${ECHO_PID:-} ${MASTER_PID:-} ${FAULT_PID:-} 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT
fail() {
  echo "FAIL $MODE: $*"
  for f in "$WORK"/*.log; do echo "--- $f"; tail -n 25 "$f"; done
  exit 1
}
rss_kb() { sed -n 's/^VmRSS:[[:space:]]*\([0-9]*\) kB/\1/p' "/proc/$1/status"; }

master_sec=() echo_sec=() fault_sec=()
if [ "$MODE" = duplicate-secure ]; then
  "$SRC/deploy/security/make_security.sh" "$WORK/creds" --device "$device" \
    --nodes master,echo,other:env >"$WORK/make.log" 2>&1 || fail "make_security.sh"
  printf 'sources:\n  - name: echo\n    id: 1\n    identity: echo\n' >"$WORK/bound.yaml"
  master_sec=(--security "$WORK/creds/master" --config "$WORK/bound.yaml")
  echo_sec=(--security "$WORK/creds/echo")
  fault_sec=(--security "$WORK/creds/other")
fi

case $MODE in
  flood) flood_s=${CDHD_FLOOD_S:-60} duration=$((flood_s + 12)) ;;
  duplicate | duplicate-secure) duration=12 ;;
  *) echo "usage: $0 BUILD_DIR SOURCE_DIR flood|duplicate|duplicate-secure" >&2; exit 2 ;;
esac

# One session: the echo, the master, the fault; the summary judged. Returns 3 when the loop
# was starved (the checks that need a running loop were not judged).
session() {
start_echo "$WORK/echo.log" "$profile" "$domain" "$device" --source-id 1 --force 0,0,2 \
  --duration $((duration + 5)) "${echo_sec[@]}"
# The master's loop on SCHED_FIFO, as deployed: without it the loop missed 1.4-1.7 % of its
# periods beside the echo and the writer on the 2-core test machine, idle otherwise.
start_master "$WORK/master.log" "$profile" "$domain" "$device" "$duration" --priority 80 \
  --summary-file "$WORK/summary.json" "${master_sec[@]}"
wait_line "$WORK/echo.log" "receiving: first pose" 10 >/dev/null || fail "no pose reached the echo"
sleep 3  # rendering at full weight, start-up allocations done

if [ "$MODE" = flood ]; then
  before=$(rss_kb "$MASTER_PID")
  "$fault" --mode flood --device-name "$device" --duration "$flood_s" --seed $$ --stream-qos light \
    --profile "$profile" --domain "$domain" >"$WORK/fault.log" 2>&1 &
  FAULT_PID=$!
  wait_exit "$FAULT_PID" $((flood_s + 30))
  [ "$EXIT_RC" = 0 ] || fail "cdhd-wire-fault exited $EXIT_RC"
  FAULT_PID=
  after=$(rss_kb "$MASTER_PID")
  [ -n "$before" ] && [ -n "$after" ] || fail "no VmRSS of the master"
  echo "flood: $(tail -n 1 "$WORK/fault.log")"
  echo "flood: master VmRSS $before kB before, $after kB after ($(((after - before) / 1024)) MB)"
  limit_kb=$((${CDHD_FLOOD_RSS_MB:-10} * 1024))
  [ $((after - before)) -le "$limit_kb" ] || fail "the master grew by $((after - before)) kB"
else
  sleep 1
  "$fault" --mode duplicate --device-name "$device" --source-id 1 --force 0,0,-6 --rate 1000 \
    --duration 3 --light-qos --profile "$profile" --domain "$domain" "${fault_sec[@]}" \
    >"$WORK/fault.log" 2>&1 &
  FAULT_PID=$!
  wait_exit "$FAULT_PID" 30
  [ "$EXIT_RC" = 0 ] || fail "cdhd-wire-fault exited $EXIT_RC"
  FAULT_PID=
  echo "$MODE: $(tail -n 1 "$WORK/fault.log")"
fi

wait_exit "$MASTER_PID" $((duration * 3 + 30))  # its duration is in cycles: longer when starved
[ "$EXIT_RC" = 0 ] || fail "cdhd-master exited $EXIT_RC"
wait_exit "$ECHO_PID" 20
[ -s "$WORK/summary.json" ] || fail "no master summary"
restarts=$(grep -c "sequence went backwards" "$WORK/master.log")
/usr/bin/python3 - "$WORK/summary.json" "$MODE" "$restarts" <<'PY'
import json, os, sys
d = json.load(open(sys.argv[1]))
mode, restarts = sys.argv[2], int(sys.argv[3])
src = next(s for s in d["sources"] if s["id"] == 1)
step = d["extremes"]["max_force_step_n"]
print(f"{mode}: cycles {d['cycles']} in {d['elapsed_s']:.1f} s at {d['rate_hz']} Hz, overruns "
      f"{d['overruns']}, stalls {d['stalls']}; source 1 accepted {src['accepted']}, lost on the wire "
      f"{src['lost_on_wire']}, writer restarts {src['writer_restarts']}, second-writer samples "
      f"refused {src['competing']}; unknown-id samples refused {d['refused_unknown_instances']}; "
      f"largest force step {step:.3f} N")
# The loop's rate, the step bound and the dips hold on a machine that lets the loop run: a
# starved loop (overruns, stalls, which restart the sources by design) makes the session
# unjudged (exit 3, repeated by the caller); the checks below them hold whatever the load.
# CDHD_WIRE_STRICT=1 judges a starved session too.
expected = d["rate_hz"] * d["elapsed_s"]
# Under the flood a stall is what the flood did to the loop, not the machine's doing: it is
# judged (by the rate and by the echo's dips, which a stall's fade-out and fade-in count).
starved = ((d["stalls"] > 0 and mode != "flood") or d["overruns"] > 0.01 * d["cycles"] or
           d["cycles"] < 0.98 * expected) and os.environ.get("CDHD_WIRE_STRICT") != "1"
if starved:
    print(f"{mode}: the loop was starved ({d['stalls']} stalls, {d['overruns']} overruns, "
          f"{d['cycles']} cycles for {expected:.0f} periods): rate, step and dip bounds not judged")
else:
    assert d["cycles"] >= 0.98 * expected, ("the loop fell behind", d["cycles"], expected)
    assert d["overruns"] <= 0.01 * d["cycles"], ("overruns", d["overruns"])
# The second writer's -6 N is never rendered: the echo's force is at most 5 N.
assert d["rendered"]["force_n"]["max"] <= 5.0 + 1e-6, d["rendered"]["force_n"]
assert restarts == 0, f"{restarts} 'restarted writer' lines"
assert src["writer_restarts"] == 0, src
# Sane: real drops only (a loaded loopback drops some); the two interleaved sequences of the
# unfixed master made hundreds of millions.
assert src["lost_on_wire"] <= 0.1 * (src["accepted"] + src["rejected"] + src["superseded"]), src
assert src["accepted"] >= (0.05 if starved else 0.5) * d["cycles"], ("the echo was not rendered", src)
if mode == "flood":
    assert d["refused_unknown_instances"] > 100000, d["refused_unknown_instances"]
    assert src["competing"] == 0, src
    assert starved or src["dip_cycles"] < 0.01 * d["cycles"], ("the echo dipped", src)
elif mode == "duplicate-secure":
    assert starved or step <= 0.2, ("force step", step)
    assert src["unauthorised"] > 100, src
    assert src["competing"] == 0, src
    assert starved or src["dip_cycles"] == 0, ("the echo dipped", src)
    names = [w for w in d["unauthorised_writers"] if w["source_id"] == 1]
    print(f"{mode}: refused as unauthorised for source 1: {names}, {src['unauthorised']} samples")
    assert names and "other" in names[0]["subject"], d["unauthorised_writers"]
    assert any("may not write" in w for w in d["warnings"]), d["warnings"]
else:
    # The echo's force is at most 5 N (--max-force 5): fading out over fade_out 50 ms moves
    # it by at most 5 N * 1 ms / 50 ms = 0.1 N per cycle; the spring's own motion adds little.
    # The second writer's -6 N against the echo's +2 N would be a step of about 8 N.
    assert starved or step <= 0.2, ("force step", step)
    assert src["competing"] > 100, src
    names = [w for w in d["competing_writers"] if w["source_id"] == 1]
    assert names and names[0]["writer"], d["competing_writers"]
    assert any("second writer" in w for w in d["warnings"]), d["warnings"]
    assert src["owner"] and src["owner"] != names[0]["writer"], (src["owner"], names)
    assert starved or src["weight"] == 1.0, ("the echo did not fade back in", src["weight"])
sys.exit(3 if starved else 0)
PY
rc=$?
[ "$rc" = 0 ] || [ "$rc" = 3 ] || fail "summary checks"
return "$rc"
}

# A starved loop (the shared 2-core machine under other work: overruns, stalls, which by
# design restart the sources) says nothing about the writer under test: the session is
# repeated, at most 3 times; then the test is skipped (77), never passed unjudged.
for attempt in 1 2 3; do
  session && { echo "ok   $MODE"; exit 0; }
  echo "$MODE: attempt $attempt: the loop was starved, the session is repeated"
  rm -f "$WORK"/*.log "$WORK/summary.json"
done
echo "SKIP $MODE: this machine starved the master's loop in 3 sessions (a loaded shared machine)"
exit 77
