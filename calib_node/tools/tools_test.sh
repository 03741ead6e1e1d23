#!/usr/bin/env bash
# The calib tools' command lines, and calib_dataset_eval on a dataset of another renderer.
#   tools_test.sh SIM_RENDER CALIB_DATASET_EVAL CALIB_INTRINSICS CALIB_PERTURB_RIG
# Each tool: --help prints its usage and exits 0; an unknown option and a lone trailing flag exit 2
# naming it. calib_dataset_eval gives the same figures on a rendered dataset and on the same
# dataset as another renderer might write it (frames.csv's columns in another order plus one of
# its own, frame indices from 100 on).
set -euo pipefail
render=$1; eval_tool=$2; intrinsics=$3; perturb=$4
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

for tool in "$eval_tool" "$intrinsics" "$perturb"; do
  name=$(basename "$tool")
  out=$("$tool" --help) || fail "$name --help exited $?"
  [[ $out == usage:* ]] || fail "$name --help printed: $out"
  set +e
  err=$("$tool" --rig 2>&1); code=$?
  set -e
  [[ $code == 2 && $err == "$name: --rig needs a value"* ]] || fail "$name --rig: exit $code, '$err'"
  set +e
  err=$("$tool" --frobnicate 2>&1); code=$?
  set -e
  [[ $code == 2 && $err == "$name: unknown option --frobnicate"* ]] || fail "$name --frobnicate: exit $code, '$err'"
done
set +e
err=$("$eval_tool" --dataset x --seeds 1,two 2>&1); code=$?
set -e
[[ $code == 2 && $err == "calib_dataset_eval: --seeds needs an integer, got 'two'"* ]] || fail "--seeds 1,two: exit $code, '$err'"

"$render" --out="$dir/ours" --preset=lab --resolution=640x480 --frames=8 --seed=1 > /dev/null 2>&1
mkdir "$dir/theirs"
cp "$dir/ours/rig.pbtxt" "$dir/ours/truth.pbtxt" "$dir/theirs/"
# Columns reversed, an extra one, frame indices shifted by 100 (the PNGs renamed to match).
awk -F, 'BEGIN { OFS = "," } NR == 1 { s = "exposure_us"; for (i = NF; i >= 1; --i) s = s OFS $i; print s; next }
         { $1 += 100; s = "500"; for (i = NF; i >= 1; --i) s = s OFS $i; print s }' "$dir/ours/frames.csv" > "$dir/theirs/frames.csv"
for cam in "$dir"/ours/cam*; do
  c=$(basename "$cam"); mkdir "$dir/theirs/$c"
  for png in "$cam"/*.png; do
    i=$((10#$(basename "$png" .png) + 100)); cp "$png" "$dir/theirs/$c/$(printf %06d $i).png"
  done
done
args=(--instants 2 --step 3 --first 0,2 --seeds 0,1)
"$eval_tool" --dataset "$dir/ours" "${args[@]}" > "$dir/ours.txt"
"$eval_tool" --dataset "$dir/theirs" "${args[@]}" > "$dir/theirs.txt"
[[ -s $dir/ours.txt ]] || fail "calib_dataset_eval printed nothing"
cmp "$dir/ours.txt" "$dir/theirs.txt" || { diff "$dir/ours.txt" "$dir/theirs.txt" >&2; fail "another renderer's dataset gave other figures"; }
echo "calib tools: usage and exit codes, and the same figures on both datasets:"
cat "$dir/ours.txt"
