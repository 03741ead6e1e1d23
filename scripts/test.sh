#!/usr/bin/env bash
# Sets up (packages, build) and runs every test through CTest.
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}
"$top/scripts/setup.sh"
cd "$build"
ctest --output-on-failure -j "${ASPARAGUS_JOBS:-2}" --timeout 600 "$@"
