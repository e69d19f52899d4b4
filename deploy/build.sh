#!/usr/bin/env bash
# Configures and builds the stack (Release, warnings as errors) into ./build.
set -euo pipefail
cd "$(dirname "$0")/.."
# With ccache (installed by deploy/setup.sh), rebuilds and other clones of the tree on this
# machine reuse the objects: paths are hashed relative to the tree.
launcher=()
if command -v ccache >/dev/null 2>&1; then
  export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCDHD_WERROR=ON "${launcher[@]}" "$@"
cmake --build build -j"$(nproc)"
