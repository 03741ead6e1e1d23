#!/usr/bin/env bash
# Sets up (packages, build) and runs the main job. Options are passed to the job; --help lists them.
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}
"$top/scripts/setup.sh"
exec "$top/deploy/run_system.sh" --build "$build" "$@"
