#!/usr/bin/env bash
# Runs the main job over the evaluation matrix (presets x speeds) and prints one Markdown table of
# the figures against the truth (docs/EVALUATION.md holds the last one). Options are passed on to
# deploy/run_system.sh (for example --resolution 960x720 --length-m 4).
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}
presets=${PRESETS:-"lab farm"}
speeds=${SPEEDS:-"1.0 1.5 2.0"}
"$top/scripts/setup.sh" >/dev/null
mkdir -p "$top/out/eval"
num() { sed -n "s/.*\"$2\": \(-\{0,1\}[0-9.e+-]*\).*/\1/p" "$1" | head -1; }
printf '| preset | speed | spears crossing | harvest recall | harvest precision | right > 5 mm from a boundary | targets on lying / weeds | duplicates | base RMSE | height RMSE | delay (median frames) | trigger->target p50 / p99 |\n'
printf '|---|---|---|---|---|---|---|---|---|---|---|---|\n'
for preset in $presets; do
  for speed in $speeds; do
    out=$top/out/eval/${preset}_${speed}
    "$top/deploy/run_system.sh" --build "$build" --preset "$preset" --speed "$speed" --out "$out" "$@" > "$out.log" 2>&1 || {
      echo "| $preset | $speed | run failed, see $out.log |"; continue; }
    j=$out/evaluation.json
    recall=$(sed -n 's/.*"recall": {"harvest": \([0-9.e+-]*\).*/\1/p' "$j")
    precision=$(sed -n 's/.*"precision": {"harvest": \([0-9.e+-]*\).*/\1/p' "$j")
    delays=$(sed -n 's/.*"decision_delay_frames": \[\([^]]*\)\].*/\1/p' "$j" | tr -d ' ' | tr ',' '\n' | sort -n)
    median=$(echo "$delays" | awk 'NF { a[n++] = $1 } END { print n ? a[int(n / 2)] : "-" }')
    latency=$(sed -n 's/.*to harvest targets: *p50 \([0-9.]*\) ms, p99 \([0-9.]*\) ms.*/\1 \/ \2 ms/p' "$out/summary.txt")
    printf '| %s | %s m/s | %s | %.1f%% | %.1f%% | %s / %s | %s | %s | %.2f mm | %.1f mm | %s | %s |\n' \
      "$preset" "$speed" "$(num "$j" expected_standing)" "$(awk -v x="$recall" 'BEGIN { print x * 100 }')" \
      "$(awk -v x="$precision" 'BEGIN { print x * 100 }')" "$(num "$j" far_from_boundary_right)" "$(num "$j" far_from_boundary)" \
      "$(num "$j" targets_on_never)" "$(num "$j" duplicate_targets)" "$(num "$j" base_rmse_mm)" \
      "$(num "$j" height_rmse_mm)" "$median" "$latency"
  done
done
