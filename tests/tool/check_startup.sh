#!/bin/bash
# The one start-up layer, from outside (docs/config.md, "Command line"): every executable
# answers a mistyped option (and cdhd / cdhd-topic a mistyped subcommand) with exit 2 and "did
# you mean"; every one that reads a config file exits 2 for an unknown key and names it; every
# --help ends with the exit-code table; --version; every node accepts --device-name, --domain
# and --profile and honours CDHD_DOMAIN (seen by `cdhd-topic topic list --domain N`, or named
# in its log; cdhd-launch passes it to its nodes); a bad CDHD_DOMAIN / CDHD_PROFILE is exit 2
# naming the variable; a deprecated spelling (--device, --light-qos, YAML light_qos) works and
# warns once.
#
#   check_startup.sh BUILD_DIR SOURCE_DIR
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
build=$1
src=$2
master=$build/master/cdhd-master
echo_bin=$build/remote/cdhd-echo
mapper=$build/remote/cdhd-mapper
robot=$build/remote/cdhd-robot-sim
venv=$build/remote/cdhd-virtual-env
monitor=$build/remote/cdhd-monitor
bench=$build/remote/cdhd-bench
topic=$build/device/cdhd-topic
cdhd=$build/device/cdhd
drive_sim=$build/device/cdhd-drive-sim
wire=$build/remote/cdhd-wire-fault
launch=$build/master/cdhd-launch
all=("$master" "$echo_bin" "$mapper" "$robot" "$venv" "$monitor" "$bench" "$topic" "$cdhd" "$drive_sim"
  "$wire" "$launch")
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
status=0
fail() {
  echo "FAIL: $*"
  status=1
}
ok() { echo "ok   $*"; }
unset CDHD_DOMAIN CDHD_PROFILE
dom=$((20 + $$ % 60))
loop=(--profile cdhd.participant.loopback)

# expect RC NEEDLE... -- CMD...: runs CMD (10 s at most), wants exit RC and every NEEDLE in its
# output (stdout and stderr).
expect() {
  local want=$1
  shift
  local needles=()
  while [ "$1" != "--" ]; do
    needles+=("$1")
    shift
  done
  shift
  local out rc=0
  out=$(timeout 20 "$@" 2>&1) || rc=$?
  if [ "$rc" != "$want" ]; then
    fail "$(basename "$1") ${*:2}: exit $rc, expected $want: $(head -c 600 <<<"$out")"
    return
  fi
  for n in "${needles[@]}"; do
    if ! grep -qF -- "$n" <<<"$out"; then
      fail "$(basename "$1") ${*:2}: the output does not say '$n': $(head -c 600 <<<"$out")"
      return
    fi
  done
  ok "$(basename "$1") ${*:2}: exit $rc"
}

# --- Every executable: --help (the exit-code table), --version, a mistyped option -----------
version=$("$echo_bin" --version | awk '{print $2}')
for b in "${all[@]}"; do
  name=$(basename "$b")
  expect 0 "Exit codes" "2  config or command-line error" "5  refused by a peer" -- "$b" --help
  expect 0 "$name $version" -- "$b" --version
  expect 2 "did you mean '--log-level'?" -- "$b" --log-levl info
done
expect 2 "did you mean 'workspace'?" -- "$cdhd" workspce volume
expect 2 "did you mean 'topic'?" -- "$topic" topik list
expect 2 "did you mean '--duration'?" -- "$topic" topic echo x/y --duratoin 1
expect 2 "did you mean '--stiffness'?" -- "$echo_bin" --stifness 5
expect 2 "did you mean '--device-name'?" -- "$mapper" --device-nmae d
expect 2 "did you mean '--no-faults'?" -- "$launch" --no-falts
expect 2 "did you mean '--source-id'?" -- "$wire" --source-di 3
# A value out of the one --duration range: 2, naming the option.
for b in "$master" "$echo_bin" "$mapper" "$robot" "$venv" "$monitor" "$drive_sim" "$wire" "$launch"; do
  expect 2 "--duration" -- "$b" --duration 0
done
expect 2 "--duration" -- "$master" --duration 86401

# --- A config file with an unknown key: 2, the key named ------------------------------------
printf 'loop:\n  rate_hz: 1000\nenable_on_strat: true\n' >"$tmp/master.yaml"
expect 2 "enable_on_strat" -- "$master" --config "$tmp/master.yaml" --no-dds --duration 1
expect 2 "enable_on_strat" -- "$drive_sim" --config "$tmp/master.yaml" --duration 1
printf 'device: cdhd\nrobto: psm1\n' >"$tmp/mapper.yaml"
expect 2 "robto" -- "$mapper" --config "$tmp/mapper.yaml" "${loop[@]}" --duration 1
printf 'robot: psm1\nrate_hx: 1000\n' >"$tmp/robot.yaml"
expect 2 "rate_hx" -- "$robot" --config "$tmp/robot.yaml" "${loop[@]}" --duration 1
{ cat "$src/deploy/scenes/default.yaml"; printf 'objcts: []\n'; } >"$tmp/scene.yaml"
expect 2 "objcts" -- "$venv" --scene "$tmp/scene.yaml" "${loop[@]}" --duration 1
{ cat "$src/deploy/configs/default.yaml"; printf 'geomtry: {}\n'; } >"$tmp/design.yaml"
expect 2 "geomtry" -- "$cdhd" model -c "$tmp/design.yaml" --pose 0,0,0,0,0,0,27.5
{ cat "$src/deploy/system/system.yaml"; printf 'duraton_s: 5\n'; } >"$tmp/system.yaml"
expect 2 "duraton_s" -- "$launch" --system "$tmp/system.yaml" --report-dir "$tmp/unknown-key"
# The shipped master configs are valid for the drive simulator too (it reads device.can).
for f in "$src/deploy/master/master.yaml" "$src/deploy/system/master.yaml" "$src/deploy/configs/can_master.yaml"; do
  [ -f "$f" ] || continue
  expect 0 -- "$drive_sim" --config "$f" --duration 0.2 --status-period 0 \
    --listen "127.0.0.1:$((47100 + $$ % 500))"
done

# The deprecated YAML spelling light_qos still works and warns; both spellings: 2.
printf 'robot: psm1\nlight_qos: true\n' >"$tmp/robot_light.yaml"
expect 0 "light_qos is deprecated" "light QoS" -- "$robot" --config "$tmp/robot_light.yaml" \
  "${loop[@]}" --domain "$dom" --duration 0.5
printf 'robot: psm1\nlight_qos: true\nstream_qos: light\n' >"$tmp/robot_both.yaml"
expect 2 "light_qos" -- "$robot" --config "$tmp/robot_both.yaml" "${loop[@]}" --duration 0.5

# --- CDHD_DOMAIN / CDHD_PROFILE ------------------------------------------------------------
expect 2 "CDHD_DOMAIN" -- env CDHD_DOMAIN=abc "$echo_bin" --duration 1
expect 2 "CDHD_DOMAIN" -- env CDHD_DOMAIN=300 "$master" --no-dds --duration 1
expect 2 "CDHD_PROFILE" -- env CDHD_PROFILE=cdhd.participant.nope "$mapper" --duration 1
expect 2 "CDHD_DOMAIN" -- env CDHD_DOMAIN=-1 "$topic" topic list
expect 2 "CDHD_DOMAIN" -- env CDHD_DOMAIN=x1 "$wire" --duration 1
expect 2 "CDHD_PROFILE" -- env CDHD_PROFILE=nope "$launch" --report-dir "$tmp/bad-profile"

# A node started with CDHD_DOMAIN=N and CDHD_PROFILE (no --domain, no --profile) is seen on
# domain N by the topic tool; a deprecated spelling (--device) works and warns once.
dev=startup$$
CDHD_DOMAIN=$dom CDHD_PROFILE=cdhd.participant.loopback "$echo_bin" --device "$dev" \
  --duration 30 >"$tmp/echo.log" 2>&1 &
pids+=($!)
seen=0
for _ in 1 2 3 4 5 6; do
  if "$topic" topic list --domain "$dom" --profile cdhd.participant.loopback --wait 2 \
    >"$tmp/list.out" 2>&1 && grep -q "$dev/servo_cf" "$tmp/list.out"; then
    seen=1
    break
  fi
done
[ "$seen" = 1 ] && ok "cdhd-echo with CDHD_DOMAIN=$dom seen by cdhd-topic topic list --domain $dom" ||
  fail "cdhd-echo with CDHD_DOMAIN=$dom not seen on domain $dom: $(cat "$tmp/list.out")"
# ... and not on the neighbouring domain (the variable, not a default, chose it).
"$topic" topic list --domain $((dom + 1)) --profile cdhd.participant.loopback --wait 1 \
  >"$tmp/list2.out" 2>&1
grep -q "$dev/servo_cf" "$tmp/list2.out" && fail "cdhd-echo also seen on domain $((dom + 1))"
kill -TERM "${pids[-1]}"
wait "${pids[-1]}" || fail "cdhd-echo (SIGTERM) exit $?"
grep -q "answering $dev/measured_cp on domain $dom" "$tmp/echo.log" ||
  fail "cdhd-echo's log does not name domain $dom: $(head -5 "$tmp/echo.log")"
n=$(grep -c -- "--device is deprecated.*use --device-name" "$tmp/echo.log")
[ "$n" = 1 ] && ok "--device (deprecated) works and warns once" ||
  fail "--device: $n deprecation warnings: $(head -5 "$tmp/echo.log")"

# cdhd-wire-fault with CDHD_DOMAIN / CDHD_PROFILE: its servo_cf seen on domain N; the deprecated
# --light-qos works and warns; SIGTERM ends it with 0 and its final line.
CDHD_DOMAIN=$dom CDHD_PROFILE=cdhd.participant.loopback "$wire" --device-name "${dev}w" \
  --rate 50 --light-qos --duration 30 >"$tmp/wire.log" 2>&1 &
pids+=($!)
seen=0
for _ in 1 2 3 4 5 6; do
  if "$topic" topic list --domain "$dom" --profile cdhd.participant.loopback --wait 2 \
    >"$tmp/list.out" 2>&1 && grep -q "${dev}w/servo_cf" "$tmp/list.out"; then
    seen=1
    break
  fi
done
[ "$seen" = 1 ] && ok "cdhd-wire-fault with CDHD_DOMAIN=$dom seen on domain $dom" ||
  fail "cdhd-wire-fault with CDHD_DOMAIN=$dom not seen on domain $dom: $(cat "$tmp/list.out")"
kill -TERM "${pids[-1]}"
wait "${pids[-1]}" || fail "cdhd-wire-fault (SIGTERM) exit $?"
grep -q "to ${dev}w/servo_cf on domain $dom" "$tmp/wire.log" ||
  fail "cdhd-wire-fault's last line does not name domain $dom: $(tail -3 "$tmp/wire.log")"
grep -q -- "--light-qos is deprecated" "$tmp/wire.log" ||
  fail "cdhd-wire-fault --light-qos: no deprecation warning: $(head -3 "$tmp/wire.log")"

# cdhd-launch with CDHD_DOMAIN / CDHD_PROFILE: the nodes' command lines get them (${domain},
# ${profile}) over the system file's dds.domain / dds.profile. A one-node system whose
# "master" is echo(1): it exits at once, so the launcher ends with 1 (a node failed).
printf 'dds: {domain: 0, profile: cdhd.participant}\nstartup_timeout_s: 1\nstop_timeout_s: 0.5\n%s\n' \
  'nodes: [{name: master, kind: master, executable: echo, args: "--domain ${domain} --profile ${profile}", summary_file: false}]' \
  >"$tmp/echo_system.yaml"
expect 1 "started master" "--domain $dom --profile cdhd.participant.loopback" "master exited on its own" -- \
  env CDHD_DOMAIN=$dom CDHD_PROFILE=cdhd.participant.loopback "$launch" \
  --system "$tmp/echo_system.yaml" --report-dir "$tmp/launch" --quiet
expect 1 "--domain $((dom + 1)) --profile cdhd.participant.loopback" -- \
  env CDHD_DOMAIN=$dom "$launch" --system "$tmp/echo_system.yaml" --report-dir "$tmp/launch2" \
  --domain $((dom + 1)) --profile cdhd.participant.loopback --quiet

# A command-line --domain wins over CDHD_DOMAIN; every node accepts --device-name, --domain
# and --profile and names the domain in its log.
run_node() {  # NAME NEEDLE CMD...: runs CMD for its --duration, wants exit 0 and NEEDLE logged
  local name=$1 needle=$2
  shift 2
  local rc=0
  CDHD_DOMAIN=$((dom + 2)) timeout 60 "$@" >"$tmp/$name.log" 2>&1 || rc=$?
  if [ "$rc" != 0 ] || ! grep -q -- "$needle" "$tmp/$name.log"; then
    fail "$name: exit $rc, log without '$needle': $(tail -5 "$tmp/$name.log")"
  else
    ok "$name: --device-name, --domain $dom over CDHD_DOMAIN=$((dom + 2)), --profile"
  fi
}
run_node echo "on domain $dom" "$echo_bin" --device-name "$dev" --domain "$dom" "${loop[@]}" \
  --duration 1
run_node mapper "on domain $dom" "$mapper" --device-name "$dev" --domain "$dom" "${loop[@]}" \
  --duration 1
run_node virtual-env "on domain $dom" "$venv" --device-name "$dev" --domain "$dom" "${loop[@]}" \
  --duration 1
run_node monitor "on domain $dom" "$monitor" --device-name "$dev" --domain "$dom" "${loop[@]}" \
  --port 0 --workspace 0 --duration 1
run_node master "DDS domain $dom" "$master" --device-name "$dev" --domain "$dom" "${loop[@]}" \
  --duration 1 --priority 0
run_node wire-fault "on domain $dom" "$wire" --device-name "$dev" --domain "$dom" "${loop[@]}" \
  --rate 100 --duration 1
# The robot simulator has no device topic (its prefix is --robot): --domain and --profile.
run_node robot-sim "on domain $dom" "$robot" --robot "${dev}r" --domain "$dom" "${loop[@]}" \
  --duration 1
exit $status
