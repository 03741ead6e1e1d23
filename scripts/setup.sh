#!/usr/bin/env bash
# Installs the Debian packages the project needs (a no-op when present), then configures and
# builds with CMake in Release. Idempotent; safe to run on every invocation.
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}

packages=(
  build-essential cmake ninja-build pkg-config
  libfastrtps-dev fastddsgen fastdds-tools
  libopencv-dev libeigen3-dev
  libprotobuf-dev protobuf-compiler
  libaravis-dev libusb-1.0-0-dev aravis-tools-cli
  libgtest-dev libgmock-dev libbenchmark-dev
  libceres-dev
  iproute2 util-linux procps
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

cmake -S "$top" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "${ASPARAGUS_JOBS:-2}"
