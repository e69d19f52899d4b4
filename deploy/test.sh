#!/usr/bin/env bash
# Set-up, build and every test: the command CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
bash deploy/build.sh
# Stale Fast DDS shared-memory segments from killed processes can block later runs.
fastdds shm clean >/dev/null 2>&1 || true
ctest --test-dir build --output-on-failure -j1 --timeout 600
