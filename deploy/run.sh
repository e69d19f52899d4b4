#!/usr/bin/env bash
# Set-up, build and the main job on its embedded default: the master-side haptic process on
# the simulated device with the echo force source as a separate process, over loopback DDS,
# for 10 s at 1 kHz (arguments: [SECONDS] [RATE_HZ]); prints the final summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
bash deploy/build.sh
fastdds shm clean >/dev/null 2>&1 || true
export CDHD_SUMMARY=${CDHD_SUMMARY:-build/cdhd_master_summary.json}
exec bash deploy/master/sim_session.sh build "${1:-10}" "${2:-1000}"
