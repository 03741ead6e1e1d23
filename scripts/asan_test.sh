#!/usr/bin/env bash
# The libraries' unit tests under AddressSanitizer and UndefinedBehaviorSanitizer: build type Asan
# (clang) in $build/asan, then each test binary; any sanitizer report fails it. Not part of CI (its
# build and the slower tests take longer than CI's budget leaves; README.md "Sanitizers").
#   bash scripts/asan_test.sh [TEST_BINARY...]
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}
if [ "${1:-}" = "--help" ] || [ "${1:-}" = "-h" ]; then
  sed -n '2,5p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
command -v clang++ >/dev/null || { echo "asan_test: needs clang++ (scripts/setup.sh installs it)" >&2; exit 2; }
tests=("$@")
[ ${#tests[@]} -gt 0 ] || tests=(common_test contract_msgs_test raw_dds_test supervisor_test sim_test recording_test
  camera_test fusion_test tracker_test calib_test calib_node_state_test)
out="$build/asan"
cmake -S "$top" -B "$out" -G Ninja -DCMAKE_BUILD_TYPE=Asan -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ >/dev/null
cmake --build "$out" -j "${ASPARAGUS_JOBS:-2}" --target "${tests[@]}"
# Fast DDS 2.9.1 itself deletes an RTPS writer's member through a pointer of another size
# (new-delete-type-mismatch in RTPSWriter::~RTPSWriter); not ours to fix, so not reported.
export ASAN_OPTIONS=${ASAN_OPTIONS:-new_delete_type_mismatch=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
failed=()
for t in "${tests[@]}"; do
  start=$(date +%s)
  if (cd "$out" && "bin/$t" > "$out/$t.log" 2>&1); then
    echo "asan_test: $t passed in $(( $(date +%s) - start )) s"
  else
    echo "asan_test: $t FAILED, the report is in $out/$t.log" >&2
    failed+=("$t")
  fi
done
[ ${#failed[@]} -eq 0 ] || { echo "asan_test: failed: ${failed[*]}" >&2; exit 1; }
