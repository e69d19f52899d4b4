#!/usr/bin/env bash
# Installs the Debian bookworm packages the stack needs (only those missing), as root.
set -euo pipefail
packages=(
  build-essential cmake git pkg-config
  libfastrtps-dev fastddsgen fastdds-tools
  libeigen3-dev libspdlog-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
  libassimp-dev
  libgtest-dev libgmock-dev libbenchmark-dev clang-format
  cyclonedds-tools python3 python3-matplotlib iproute2 procps
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  [ "$(id -u)" -eq 0 ] || { echo "error: run as root to install packages" >&2; exit 1; }
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
