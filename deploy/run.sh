#!/usr/bin/env bash
# Set-up, build and the main job: the whole system on loopback DDS for one scripted operator
# session (~20 s): cdhd-master on the simulated device, cdhd-mapper with cdhd-robot-sim,
# cdhd-virtual-env and the cdhd-echo test spring, as separate processes started by
# cdhd-launch from deploy/system/system.yaml. One line per second, then the report (also
# build/system/report.json and report.txt); exits 0 only when every stream met its budget.
# Arguments go to cdhd-launch (--duration S, --disable NODE, --no-faults, --plan FILE, --help).
# The master with the echo alone, as before: deploy/master/sim_session.sh build 10 1000.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
bash deploy/build.sh
fastdds shm clean >/dev/null 2>&1 || true
exec build/master/cdhd-launch --system deploy/system/system.yaml --report-dir build/system "$@"
