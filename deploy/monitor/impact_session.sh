#!/bin/sh
# Does the monitor slow the master? Interleaved simulated sessions (cdhd-master --device sim
# + cdhd-echo over loopback DDS, as deploy/master/sim_session.sh) without and with
# cdhd-monitor attached, and with a headless Chromium page open on the monitor; prints the
# master's loop period jitter and pose -> force round trip of every run from its summary.
#
#   deploy/monitor/impact_session.sh [BUILD_DIR] [SECONDS] [ROUNDS]
#
# Environment: CDHD_DOMAIN (default 44), CDHD_PROFILE (cdhd.participant.loopback.udp),
# CDHD_IMPACT_DIR (where the summaries go; default a temporary directory).
set -eu
build=${1:-build}
seconds=${2:-10}
rounds=${3:-2}
domain=${CDHD_DOMAIN:-44}
profile=${CDHD_PROFILE:-cdhd.participant.loopback.udp}
out=${CDHD_IMPACT_DIR:-$(mktemp -d)}
mkdir -p "$out"
pin=
n=$(nproc)
if [ "$n" -ge 2 ] && command -v taskset >/dev/null 2>&1; then
  pin="taskset -c $(seq 0 $((n - 1)) | grep -vx 1 | paste -sd, -)"  # off the loop's CPU 1
fi
variants=${CDHD_IMPACT_VARIANTS:-"none monitor page"}
command -v chromium >/dev/null 2>&1 || variants="none monitor"

run() {  # run VARIANT ROUND
  device=imp$$_$2_$1
  pids=
  $pin "$build/remote/cdhd-echo" --profile "$profile" --domain "$domain" --device-name "$device" \
    --stiffness 50 --max-force 5 --stream-qos light >"$out/$device.echo.log" 2>&1 &
  pids="$pids $!"
  if [ "$1" != none ]; then
    port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
    $pin "$build/remote/cdhd-monitor" --profile "$profile" --domain "$domain" --device-name "$device" \
      --port "$port" --token impact-session-token >"$out/$device.monitor.log" 2>&1 &
    pids="$pids $!"
    if [ "$1" = page ]; then
      sleep 1
      $pin chromium --headless=new --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader \
        --user-data-dir="$out/chromium-$device" --remote-debugging-port=0 --window-size=1400,1150 \
        "http://127.0.0.1:$port/" >"$out/$device.chromium.log" 2>&1 &
      pids="$pids $!"
      sleep 4  # the page loads and starts streaming before the session starts
    fi
  fi
  "$build/master/cdhd-master" --device sim --profile "$profile" --domain "$domain" \
    --device-name "$device" --duration "$seconds" --enable --wait-sources 1 --stream-qos light \
    --summary-file "$out/$device.json" >"$out/$device.master.log" 2>&1 || true
  for p in $pids; do kill -TERM "$p" 2>/dev/null || true; done
  for p in $pids; do wait "$p" 2>/dev/null || true; done
  python3 - "$out/$device.json" "$1" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
jit = j["jitter_us"]
rtt = j["sources"][0]["rtt_us"]
print(f'{sys.argv[2]:8s} jitter p50 {jit["p50"]:6.0f} p99 {jit["p99"]:6.0f} p99.9 {jit["p999"]:6.0f} '
      f'max {jit["max"]:7.0f} us | round trip p50 {rtt["p50"]:5.0f} p99 {rtt["p99"]:6.0f} us '
      f'| overruns {j["overruns"]}')
PY
}

echo "$rounds rounds of $seconds s at 1 kHz, variants: $variants (summaries in $out)"
r=1
while [ "$r" -le "$rounds" ]; do
  for v in $variants; do run "$v" "$r"; done
  r=$((r + 1))
done
