#!/usr/bin/env bash
# Set-up, build and the main job on its embedded default.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
bash deploy/build.sh
exec build/device/cdhd demo "$@"
