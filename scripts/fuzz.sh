#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang (AddressSanitizer and UBSan) into $build/fuzz and
# runs each for SECONDS (default 60) from its seed corpus (fuzz/corpus/<target>, copied to
# $build/fuzz/corpus/<target>, where new inputs accumulate across runs). Every target by default.
# Exit 0 when no target crashed; 1 with the crashing input's path (fuzz/README.md: reproducing);
# 77 (CTest's skip) when clang++ is absent.
#   bash scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}
if [ "${1:-}" = "--help" ] || [ "${1:-}" = "-h" ]; then
  sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
seconds=${1:-60}
[[ "$seconds" =~ ^[0-9]+$ ]] || { echo "fuzz: SECONDS must be a whole number, got '$seconds'" >&2; exit 2; }
shift || true
command -v clang++ >/dev/null || { echo "fuzz: skipped: needs clang++ (scripts/setup.sh installs it)" >&2; exit 77; }
out="$build/fuzz"
cmake -S "$top" -B "$out" -G Ninja -DCMAKE_BUILD_TYPE=Asan -DASPARAGUS_FUZZ=ON \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ >/dev/null
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  mapfile -t targets < <(sed -n 's/^asparagus_fuzzer(\([a-z_]*\).*/\1/p' "$top/fuzz/CMakeLists.txt")
fi
cmake --build "$out" -j "${ASPARAGUS_JOBS:-2}" --target "${targets[@]}"
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
status=0
for t in "${targets[@]}"; do
  corpus="$out/corpus/$t"
  mkdir -p "$corpus" "$out/crashes/$t"
  cp -n "$top/fuzz/corpus/$t"/* "$corpus"/ 2>/dev/null || true
  echo "fuzz: $t for ${seconds} s"
  if ! "$out/bin/$t" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
      -artifact_prefix="$out/crashes/$t/" "$corpus" > "$out/$t.log" 2>&1; then
    echo "fuzz: $t FAILED; the input is in $out/crashes/$t/, the report in $out/$t.log" >&2
    tail -n 40 "$out/$t.log" >&2
    status=1
  fi
  grep -E "^stat::(number_of_executed_units|average_exec_per_sec|new_units_added)" "$out/$t.log" | tr '\n' ' '
  echo
done
exit $status
