#!/usr/bin/env bash
# Configures and builds the stack (Release, warnings as errors) into ./build.
set -euo pipefail
cd "$(dirname "$0")/.."
source deploy/ccache_env.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCDHD_WERROR=ON "${launcher[@]}" "$@"
cmake --build build -j"$(nproc)"
