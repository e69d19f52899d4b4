#!/bin/bash
# Two hosts on one machine: two network namespaces joined by a veth pair (10.77.0.1/24 and
# 10.77.0.2/24), cdhd-master (simulated device) in the first, cdhd-echo in the second, UDPv4
# only, each participant whitelisting its own veth address (deploy/dds/make_lan_profiles.sh).
# Variants, each must exchange force (the echo source accepted, the master's round trip
# measured) and reports the master's round trip:
#   multicast  simple discovery over multicast on the veth
#   server     Fast DDS discovery server (`fastdds discovery -i 0 -l 10.77.0.1 -p 11811`
#              in the first namespace), both nodes its clients
#   secure     simple discovery with DDS Security (deploy/security/make_security.sh)
# Needs root and `ip netns`; otherwise it is skipped (exit 77). The namespaces are removed
# on exit.
#
#   check_two_hosts.sh BUILD_DIR SOURCE_DIR [VARIANT...]
#
# Environment: CDHD_TWO_HOSTS_DURATION_S (6) master run per variant after the first pose.
. "$(dirname "$0")/no_leftovers.sh"  # fails the test if it leaves anything behind
set -u
BUILD=$1
SRC=$2
shift 2
[ $# -gt 0 ] || set -- multicast server secure
duration=${CDHD_TWO_HOSTS_DURATION_S:-6}
if [ "$(id -u)" != 0 ]; then
  echo "SKIP: needs root (network namespaces)"
  exit 77
fi
if ! command -v ip >/dev/null || ! ip netns list >/dev/null 2>&1; then
  echo "SKIP: 'ip netns' is not available (iproute2)"
  exit 77
fi
NA=cdhdA$$ NB=cdhdB$$ VA=cdA$$ VB=cdB$$
A=10.77.0.1 B=10.77.0.2
WORK=$(mktemp -d)
PIDS=()
GROUPS_=()  # process groups (the discovery server: a wrapper and the server it runs)
cleanup() {
  for g in "${GROUPS_[@]}"; do kill -KILL -- "-$g" 2>/dev/null; done
  for p in "${PIDS[@]}"; do kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null
  ip netns del "$NA" 2>/dev/null
  ip netns del "$NB" 2>/dev/null
  rm -rf "$WORK"
}
trap cleanup EXIT
if ! { ip netns add "$NA" && ip netns add "$NB" &&
  ip link add "$VA" type veth peer name "$VB" &&
  ip link set "$VA" netns "$NA" && ip link set "$VB" netns "$NB" &&
  ip -n "$NA" addr add "$A/24" dev "$VA" && ip -n "$NB" addr add "$B/24" dev "$VB" &&
  ip -n "$NA" link set lo up && ip -n "$NB" link set lo up &&
  ip -n "$NA" link set "$VA" up && ip -n "$NB" link set "$VB" up; }; then
  echo "SKIP: cannot create the network namespaces and the veth pair here"
  exit 77
fi
# Multicast (discovery) leaves through the veth: the namespaces have no default route.
ip -n "$NA" route add 224.0.0.0/4 dev "$VA"
ip -n "$NB" route add 224.0.0.0/4 dev "$VB"
if command -v ping >/dev/null; then
  ip netns exec "$NA" ping -c1 -W2 "$B" >/dev/null 2>&1 || { echo "FAIL: $A cannot reach $B"; exit 1; }
fi

lan=$SRC/deploy/dds/make_lan_profiles.sh
"$lan" "$WORK/a.xml" --address "$A" --server "$A:11811" >/dev/null
"$lan" "$WORK/b.xml" --address "$B" --server "$A:11811" >/dev/null
master=$BUILD/master/cdhd-master
echo_bin=$BUILD/remote/cdhd-echo
status=0
report=()

wait_for() {  # wait_for LOG PATTERN TIMEOUT_S
  local i
  for i in $(seq 1 $(($3 * 10))); do
    grep -qE -- "$2" "$1" 2>/dev/null && return 0
    sleep 0.1
  done
  return 1
}

stop_pid() {  # stop_pid PID TIMEOUT_S: SIGTERM, then SIGKILL after the timeout
  local i
  kill -TERM "$1" 2>/dev/null
  for i in $(seq 1 $(($2 * 10))); do kill -0 "$1" 2>/dev/null || break; sleep 0.1; done
  kill -KILL "$1" 2>/dev/null
  wait "$1" 2>/dev/null
}

stop_group() {  # stop_group PID TIMEOUT_S: the process group PID leads; SIGINT (the server
  # then removes its shared-memory segments, as on Ctrl-C), SIGKILL after the timeout
  local i
  kill -INT -- "-$1" 2>/dev/null
  for i in $(seq 1 $(($2 * 10))); do kill -0 -- "-$1" 2>/dev/null || break; sleep 0.1; done
  kill -KILL -- "-$1" 2>/dev/null
  wait "$1" 2>/dev/null
}

run_variant() {  # run_variant NAME PROFILE [SECURITY_ROOT]
  local name=$1 profile=$2 sec=${3:-}
  local device=twohosts$$_$name
  local margs=() eargs=()
  if [ -n "$sec" ]; then
    margs=(--security "$sec/master")
    eargs=(--security "$sec/echo")
  fi
  ip netns exec "$NA" env FASTRTPS_DEFAULT_PROFILES_FILE="$WORK/a.xml" "$master" --device sim \
    --enable --duration $((duration + 20)) --profile "$profile" --device-name "$device" \
    --stream-qos light "${margs[@]}" >"$WORK/$name.master.log" 2>&1 &
  local mpid=$!
  PIDS+=("$mpid")
  ip netns exec "$NB" env FASTRTPS_DEFAULT_PROFILES_FILE="$WORK/b.xml" "$echo_bin" \
    --profile "$profile" --device-name "$device" --stiffness 50 --max-force 5 --stream-qos light \
    "${eargs[@]}" >"$WORK/$name.echo.log" 2>&1 &
  local epid=$!
  PIDS+=("$epid")
  if wait_for "$WORK/$name.echo.log" "receiving: first pose" 30; then
    sleep "$duration"
  else
    echo "FAIL $name: the echo ($B) got no pose from the master ($A) within 30 s"
  fi
  stop_pid "$mpid" 30
  stop_pid "$epid" 10
  local line accepted n p50 p99
  line=$(grep "summary: source 'echo'" "$WORK/$name.master.log" || true)
  accepted=$(echo "$line" | sed -n 's/.*accepted \([0-9]*\),.*/\1/p')
  n=$(echo "$line" | sed -n 's/.*round trip n=\([0-9]*\).*/\1/p')
  p50=$(echo "$line" | sed -n 's/.*round trip n=[0-9]* p50 \([0-9.]*\) us.*/\1/p')
  p99=$(echo "$line" | sed -n 's/.*p99 \([0-9.]*\) us.*/\1/p')
  local first
  first=$(sed -n 's/.*first pose \([0-9.]*\) ms after start.*/\1/p' "$WORK/$name.echo.log" | head -n1)
  if [ "${accepted:-0}" -gt 0 ] && [ "${n:-0}" -gt 0 ]; then
    echo "ok   $name: master $A <-> echo $B over UDP ($profile${sec:+, DDS Security}): accepted $accepted, round trip n=$n p50 $p50 us, p99 $p99 us; echo's first pose ${first:-?} ms after its start"
    report+=("$name p50 $p50 us p99 $p99 us")
  else
    echo "FAIL $name: no force exchanged (master summary: ${line:-none})"
    for f in "$WORK/$name.master.log" "$WORK/$name.echo.log"; do
      echo "--- $f"
      tail -n 25 "$f"
    done
    status=1
  fi
}

for variant in "$@"; do
  case $variant in
    multicast) run_variant multicast cdhd.participant.lan ;;
    server)
      command -v fastdds >/dev/null || { echo "SKIP server: fastdds (fastdds-tools) not found"; continue; }
      # `fastdds discovery` (Python) runs fast-discovery-server as its child and does not
      # pass SIGTERM on: both in a process group of their own (setsid), stopped as a group.
      ip netns exec "$NA" setsid fastdds discovery -i 0 -l "$A" -p 11811 >"$WORK/server.log" 2>&1 &
      server_pid=$!
      GROUPS_+=("$server_pid")
      sleep 1  # (its output is buffered: nothing to wait for)
      run_variant server cdhd.participant.lan.client
      stop_group "$server_pid" 5
      ;;
    secure)
      "$SRC/deploy/security/make_security.sh" "$WORK/sec" --nodes master,echo \
        --device "twohosts$$_secure" >"$WORK/sec.log" 2>&1 || { cat "$WORK/sec.log"; status=1; continue; }
      run_variant secure cdhd.participant.lan "$WORK/sec"
      ;;
    *) echo "unknown variant '$variant' (multicast, server, secure)"; status=2 ;;
  esac
done
echo "two hosts (master's round trip): ${report[*]:-none}"
exit $status
