#!/bin/bash
# Stale shared memory: the whole system on a shared-memory participant profile
# (cdhd.participant.loopback.shm), the environment killed with SIGKILL in contact and
# started again (deploy/system/faults_shm.yaml). Asserted:
#  - the restart is not blocked: the environment is back at full weight (it communicates
#    again) and cdhd-launch's checks pass (exit 0);
#  - run twice on the same domain: the second starts with the first one's segments still in
#    /dev/shm and is not blocked either;
#  - what is left after a run is mapped by no process (harmless). Fast DDS 2.9.1 leaves its
#    port segments (fastrtps_port<N>) also after clean exits, and `fastdds shm clean` does
#    not count them as zombies: the test removes its own.
#
#   check_system_shm.sh BUILD_DIR SOURCE_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
launch="$BUILD/master/cdhd-launch"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
domain=$((40 + $$ % 30))
fail=0
shm_segments() { (cd /dev/shm 2>/dev/null && ls -d fastrtps_* sem.fastrtps_* 2>/dev/null) | sort; }
shm_before=$(shm_segments)
for run in 1 2; do
# Run 2 starts on the same domain with run 1's segments still in /dev/shm.
"$launch" --system "$SRC/deploy/system/system.yaml" --plan "$SRC/deploy/system/faults_shm.yaml" \
  --profile cdhd.participant.loopback.shm --report-dir "$WORK/shm$run" --domain "$domain" --quiet --no-fifo \
  >"$WORK/shm$run.out" 2>&1
rc=$?
sed -n '/^faults/,/^topics/p' "$WORK/shm$run/report.txt" 2>/dev/null
grep "FAIL\]" "$WORK/shm$run/report.txt" 2>/dev/null
python3 - "$WORK/shm$run/report.json" "$rc" "$run" <<'PY' || fail=1
import json, os, sys
r = json.load(open(sys.argv[1])); rc = int(sys.argv[2]); run = sys.argv[3]
bad = []
def need(c, w):
    print(("ok   " if c else "FAIL ") + "run %s: " % run + w)
    if not c: bad.append(w)
need(rc == 0, "cdhd-launch exit 0 on the shared-memory profile (exit %d)" % rc)
need(r["system"]["profile"].endswith(".shm"), "profile %s" % r["system"]["profile"])
f = r["faults"][0]
need(f["action"] == "kill" and f["back"], "the killed environment is back at full weight "
     "%.2f s after its restart (not blocked)" % f["pickup_s"])
need(r["nodes"]["env"]["runs"] == 2 and r["nodes"]["env"]["exit_codes"] == [0],
     "env: two runs, the second stopped cleanly (%s)" % r["nodes"]["env"]["exit_codes"])
for name, n in r["nodes"].items():
    need(n["exit_codes"] and all(c == 0 for c in n["exit_codes"]), "%s exited 0 (%s)" %
         (name, n["exit_codes"]))
left = r["shm_segments_left"]
print("     segments left after the run, mapped by no process: %s" % (", ".join(left) or "none"))
open(sys.argv[1] + ".left", "w").write("\n".join(left))
sys.exit(1 if bad else 0)
PY
done
# What is left is mapped by no process (harmless: run 2 and the restarted node were not
# blocked by it). Fast DDS 2.9.1 leaves its port segments (fastrtps_port<N> and their
# sem.*_mutex) after clean exits too, and `fastdds shm clean` does not count them as
# zombies; remove this test's own (new since its start, unmapped) ones.
for run in 1 2; do
  [ -s "$WORK/shm$run/report.json.left" ] || continue
  while read -r s; do
    if grep -qs "/dev/shm/$s" /proc/[0-9]*/maps; then echo "FAIL $s is mapped"; fail=1; fi
    rm -f "/dev/shm/$s" "/dev/shm/sem.${s}_mutex"
  done <"$WORK/shm$run/report.json.left"
done
# The report lists what was left when the launcher ended; a segment a node's last participant
# released after that list was taken is removed here too: every one new since the test's
# start that no process maps or holds open.
for s in $(comm -13 <(echo "$shm_before") <(shm_segments)); do
  grep -qsE "/dev/shm/$s( \(deleted\))?\$" /proc/[0-9]*/maps && continue
  find /proc/[0-9]*/fd -lname "/dev/shm/$s" 2>/dev/null | grep -q . && continue
  rm -f "/dev/shm/$s"
done
exit $fail
