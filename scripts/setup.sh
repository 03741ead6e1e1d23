#!/usr/bin/env bash
# Installs the Debian packages the project needs (a no-op when present), then configures and
# builds with CMake in Release. Idempotent; safe to run on every invocation.
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}

packages=(
  build-essential cmake ninja-build pkg-config
  clang libclang-rt-14-dev  # the libFuzzer targets (scripts/fuzz.sh, the fuzz_short test)
  libfastrtps-dev fastddsgen fastdds-tools
  libopencv-dev libeigen3-dev
  libprotobuf-dev protobuf-compiler
  libaravis-dev libusb-1.0-0-dev aravis-tools-cli
  libgtest-dev libgmock-dev libbenchmark-dev
  libceres-dev
  liblz4-dev libzstd-dev zlib1g-dev
  libwebsocketpp-dev libasio-dev nlohmann-json3-dev
  cyclonedds-dev cyclonedds-tools
  chromium
  iproute2 util-linux procps
  nftables  # packet loss between the hosts (run_multihost.sh --loss-percent)
  faketime  # a wall-clock step in front of a node (tests/deploy/clock_jump_test.cc)
  systemd  # systemd-analyze verify of deploy/systemd (tests/deploy/systemd_units_test.sh)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# node and npm run the MCAP ecosystem's readers (recording tests) and the page and Foxglove client checks
# (monitoring tests); Debian 12's nodejs 18 will do, or a nodejs that bundles npm.
command -v node >/dev/null && command -v npm >/dev/null || missing+=(nodejs npm)
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The npm packages of tests/recording/mcap_check (the MCAP readers) and tests/monitoring/page_check
# (playwright-core, driving Debian's chromium), as their package-lock.json pin them; again only when
# a lock file changed.
for check in "$top/tests/recording/mcap_check" "$top/tests/monitoring/page_check"; do
  if ! cmp -s "$check/package-lock.json" "$check/node_modules/.installed-lock.json" 2>/dev/null; then
    echo "setup: installing the npm packages of ${check#"$top"/}"
    (cd "$check" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
    cp "$check/package-lock.json" "$check/node_modules/.installed-lock.json"
  fi
done

cmake -S "$top" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "${ASPARAGUS_JOBS:-2}"
