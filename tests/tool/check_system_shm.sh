#!/bin/bash
# Stale shared memory: the whole system on a shared-memory participant profile
# (cdhd.participant.loopback.shm), the environment killed with SIGKILL in contact and
# started again (deploy/system/faults_shm.yaml). Asserted:
#  - the restart is not blocked: the environment is back at full weight (it communicates
#    again) and cdhd-launch's checks pass (exit 0);
#  - the killed process' segments: left in /dev/shm (a SIGKILLed process cannot remove
#    them), mapped by no process (harmless: the restarted node made its own), and removed by
#    `fastdds shm clean`.
#
#   check_system_shm.sh BUILD_DIR SOURCE_DIR
set -u
BUILD=$1
SRC=$2
launch="$BUILD/master/cdhd-launch"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
domain=$((40 + $$ % 30))
fail=0
"$launch" --system "$SRC/deploy/system/system.yaml" --plan "$SRC/deploy/system/faults_shm.yaml" \
  --profile cdhd.participant.loopback.shm --report-dir "$WORK/shm" --domain "$domain" --quiet \
  >"$WORK/shm.out" 2>&1
rc=$?
sed -n '/^faults/,/^topics/p' "$WORK/shm/report.txt" 2>/dev/null
grep "FAIL\]" "$WORK/shm/report.txt" 2>/dev/null
python3 - "$WORK/shm/report.json" "$rc" <<'PY' || fail=1
import json, os, sys
r = json.load(open(sys.argv[1])); rc = int(sys.argv[2])
bad = []
def need(c, w):
    print(("ok   " if c else "FAIL ") + w)
    if not c: bad.append(w)
need(rc == 0, "cdhd-launch exit 0 on the shared-memory profile (exit %d)" % rc)
need(r["system"]["profile"].endswith(".shm"), "profile %s" % r["system"]["profile"])
f = r["faults"][0]
need(f["action"] == "kill" and f["back"], "the killed environment is back at full weight "
     "%.2f s after its restart (not blocked)" % f["pickup_s"])
need(r["nodes"]["env"]["runs"] == 2 and r["nodes"]["env"]["exit_codes"] == [0],
     "env: two runs, the second stopped cleanly (%s)" % r["nodes"]["env"]["exit_codes"])
left = r["shm_segments_left"]
print("     segments left by the killed process: %s" % (", ".join(left) or "none"))
open(sys.argv[1] + ".left", "w").write("\n".join(left))
sys.exit(1 if bad else 0)
PY
# The left segments are mapped by no process; `fastdds shm clean` removes them.
if [ -s "$WORK/shm/report.json.left" ]; then
  mapped=0
  while read -r s; do
    grep -qs "/dev/shm/$s" /proc/[0-9]*/maps && mapped=1
  done <"$WORK/shm/report.json.left"
  if [ $mapped -eq 0 ]; then echo "ok   the left segments are mapped by no process"; else echo "FAIL a left segment is mapped"; fail=1; fi
  fastdds shm clean >/dev/null 2>&1
  still=0
  while read -r s; do [ -e "/dev/shm/$s" ] && still=1; done <"$WORK/shm/report.json.left"
  if [ $still -eq 0 ]; then echo "ok   fastdds shm clean removed them"; else echo "FAIL fastdds shm clean left some"; fail=1; fi
else
  echo "ok   no segment left behind"
fi
exit $fail
