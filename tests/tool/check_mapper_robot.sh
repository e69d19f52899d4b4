#!/bin/bash
# cdhd-mapper and cdhd-robot-sim as processes: --help runs nothing and lists the config keys;
# config errors and bad numbers are refused naming the field / option; the shipped configs
# run; both nodes find each other on loopback (the mapper commands the robot's pose, the robot
# applies it), exit 0 on SIGTERM / SIGINT and write their summary JSON.
#
#   check_mapper_robot.sh BUILD_DIR SOURCE_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
build=$1
src=$2
mapper=$build/remote/cdhd-mapper
robot=$build/remote/cdhd-robot-sim
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  rm -rf "$tmp"
}
trap cleanup EXIT
status=0
fail() {
  echo "FAIL $*"
  status=1
}
dds=(--profile cdhd.participant.loopback.udp --domain 78)

for bin in "$mapper" "$robot"; do
  name=$(basename "$bin")
  if ! out=$(timeout 10 "$bin" --help 2>&1); then
    fail "$name --help: non-zero exit"
  elif ! echo "$out" | grep -q "Config keys"; then
    fail "$name --help: no config key table"
  else
    echo "ok   $name --help"
  fi
  for v in nan -1; do
    out=$(timeout 10 "$bin" "${dds[@]}" --duration "$v" 2>&1)
    rc=$?
    if [ "$rc" = 0 ] || [ "$rc" = 124 ] || ! echo "$out" | grep -q -- "--duration"; then
      fail "$name --duration $v: rc $rc: $out"
    fi
  done
  echo "ok   $name refuses bad --duration values"
done

refuse_config() {  # bin, yaml text, expected field
  printf '%b' "$2" >"$tmp/bad.yaml"
  out=$(timeout 10 "$1" "${dds[@]}" --config "$tmp/bad.yaml" 2>&1)
  rc=$?
  if [ "$rc" = 0 ] || [ "$rc" = 124 ] || ! echo "$out" | grep -qF -- "$3"; then
    fail "$(basename "$1") config naming $3: rc $rc: $out"
  else
    echo "ok   $(basename "$1") refuses: $(echo "$out" | head -1)"
  fi
}
refuse_config "$mapper" 'mapping:\n  translation_scale: 50\n' mapping.translation_scale
refuse_config "$mapper" 'mapping:\n  workspace:\n    min_m: [0, 0, 0]\n    max_m: [0.1, 0.1, -0.1]\n' 'mapping.workspace.max_m[2]'
refuse_config "$mapper" 'mapping:\n  jaw:\n    rate: 3\n' rate
refuse_config "$robot" 'sim:\n  tissues:\n    - shape: cube\n' 'sim.tissues[0].shape'
refuse_config "$robot" 'sim:\n  grasp_object:\n    width_m: 0.05\n    jaw_length_m: 0.01\n' sim.grasp_object.width_m
refuse_config "$robot" 'backend: hardware\n' backend

# Both nodes on loopback with the shipped configs and unique names, with the specified and
# with the light stream QoS (--stream-qos light on both ends).
session() {
qos=("$@")
p=t$$_${#qos[@]}
"$robot" "${dds[@]}" "${qos[@]}" --config "$src/deploy/remote/robot_sim.yaml" --robot "${p}r" \
  --summary-file "$tmp/robot.json" >"$tmp/robot.log" 2>&1 &
rpid=$!
pids+=("$rpid")
"$mapper" "${dds[@]}" "${qos[@]}" --config "$src/deploy/remote/mapper.yaml" --device-name "${p}d" --robot "${p}r" \
  --name "${p}m" --summary-file "$tmp/mapper.json" >"$tmp/mapper.log" 2>&1 &
mpid=$!
pids+=("$mpid")
# The robot says ACTIVE once it applies the mapper's servo_cp (discovery can take seconds).
for _ in $(seq 200); do
  grep -q "state ACTIVE" "$tmp/robot.log" && break
  sleep 0.1
done
grep -q "state ACTIVE" "$tmp/robot.log" || fail "the robot never applied a servo_cp: $(cat "$tmp/robot.log")"
sleep 0.5
kill -TERM "$mpid"
wait "$mpid"
rc=$?
[ "$rc" = 0 ] || fail "cdhd-mapper: exit $rc on SIGTERM: $(tail -5 "$tmp/mapper.log")"
kill -INT "$rpid"
wait "$rpid"
rc=$?
[ "$rc" = 0 ] || fail "cdhd-robot-sim: exit $rc on SIGINT: $(tail -5 "$tmp/robot.log")"
pids=()
if ! python3 - "$tmp/mapper.json" "$tmp/robot.json" "${qos[*]:-spec}" <<'PY'; then
import json, sys
m = json.load(open(sys.argv[1]))
r = json.load(open(sys.argv[2]))
errors = []
if m["robot_poses"] <= 0: errors.append("mapper: no robot pose received")
if m["commands"] <= 0: errors.append("mapper: no servo_cp commanded")
if m["master_poses"] != 0: errors.append("mapper: master poses without a master")
if m["state"] != "WAITING": errors.append("mapper: state %s, not WAITING (no master)" % m["state"])
for key in ("lost", "deadline_missed", "robot_sample_age_us", "pose_to_answer_us", "cycles"):
    if key not in m: errors.append("mapper summary lacks " + key)
if r["commands"] <= 0: errors.append("robot: no servo_cp applied")
if r["published"] <= 0: errors.append("robot: nothing published")
if r["kind"] != "robot-sim": errors.append("robot kind " + r["kind"])
for key in ("lost", "deadline_missed", "servo_cp_age_us", "state"):
    if key not in r: errors.append("robot summary lacks " + key)
print("\n".join(errors) if errors else
      "ok   summaries (%s): mapper robot poses %d, servo_cp %d; robot applied %d, published %d"
      % (sys.argv[3], m["robot_poses"], m["commands"], r["commands"], r["published"]))
sys.exit(1 if errors else 0)
PY
  fail "summaries"
fi
}
session
session --stream-qos light
exit $status
