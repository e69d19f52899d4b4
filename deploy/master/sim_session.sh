#!/bin/sh
# One simulated haptic session over loopback DDS: the simulated device (cdhd-master
# --device sim) and the echo force source (cdhd-echo) as separate processes, for a fixed
# duration; prints the master's final summary (loop timing, per-topic traffic and loss,
# pose -> force round trip from the echoed seq) and writes it as JSON.
#
#   deploy/master/sim_session.sh [BUILD_DIR] [SECONDS] [RATE_HZ]
#
# Environment: CDHD_DOMAIN (default 42), CDHD_PROFILE (default cdhd.participant.loopback.udp),
# CDHD_SUMMARY (default ./cdhd_master_summary.json), CDHD_STREAM_QOS (light (default) or spec:
# the 1 kHz stream profiles of both processes, see docs/dds.md).
set -eu
build=${1:-build}
seconds=${2:-10}
rate=${3:-1000}
domain=${CDHD_DOMAIN:-42}
profile=${CDHD_PROFILE:-cdhd.participant.loopback.udp}
summary=${CDHD_SUMMARY:-cdhd_master_summary.json}
device=sim$$
qos=${CDHD_STREAM_QOS:-light}
case "$qos" in
  light) echo_qos="--stream-qos light" ;;
  spec) echo_qos= ;;
  *) echo "CDHD_STREAM_QOS must be light or spec" >&2; exit 2 ;;
esac

# The master pins its loop thread to CPU 1 (deploy/master/master.yaml): keep the echo off it.
pin=
n=$(nproc)
if [ "$n" -ge 2 ] && command -v taskset >/dev/null 2>&1; then
  pin="taskset -c $(seq 0 $((n - 1)) | grep -vx 1 | paste -sd, -)"
fi

$pin "$build/remote/cdhd-echo" --profile "$profile" --domain "$domain" --device-name "$device" \
  --stiffness 50 --max-force 5 $echo_qos &
echo_pid=$!
trap 'kill -TERM $echo_pid 2>/dev/null || true' EXIT INT TERM

status=0
"$build/master/cdhd-master" --device sim --profile "$profile" --domain "$domain" \
  --device-name "$device" --rate "$rate" --duration "$seconds" --enable --wait-sources 1 \
  --stream-qos "$qos" \
  --summary-file "$summary" || status=$?
kill -TERM $echo_pid 2>/dev/null || true
wait $echo_pid 2>/dev/null || true
trap - EXIT INT TERM
exit $status
