#!/bin/sh
# The separation table of camera_node/README.md in one command:
#   camera_node/tools/separation_table.sh <build dir> [work dir] [--train]
# Renders (once; kept in the work dir) every simulator preset that has spears, 3 cameras,
# 12 frames 0.3 m apart (--rate=5), with labels, at 640x480: held-out seed 5 for the table
# (and farm under dim warm light, seed 6), seed 3 for training. --train refits
# camera_node/models/learned_field.pbtxt on lab and farm seed 3 at 640x480 and at 960x720 (the
# main job's resolution): every field* stress preset is held out. Writes <work dir>/separation.md.
set -eu
build=${1:?usage: separation_table.sh <build dir> [work dir] [--train]}
work=${2:-/tmp/camera_separation}
here=$(cd "$(dirname "$0")/.." && pwd)
bin=$build/bin
mkdir -p "$work"
render() {  # name seed preset [options]
  name=$1 seed=$2 preset=$3; shift 3
  [ -f "$work/$name/truth.pbtxt" ] || "$bin/sim_render" --out="$work/$name" --preset="$preset" \
    --seed="$seed" --frames=12 --rate=5 --labels --threads=2 "$@" > /dev/null 2>&1
}
tables=""
for p in lab farm field field_warm field_cold field_sun field_wet field_srgb field_jpeg; do
  render "${p}_s5" 5 "$p" --resolution=640x480
  tables="$tables --dataset $p=$work/${p}_s5"
done
render farm_dim_warm_s6 6 farm --resolution=640x480 --exposure=0.6 --daylight=0.6 --colour-temperature=3500
tables="$tables --dataset farm_dim_warm=$work/farm_dim_warm_s6"
if [ "${3:-}" = "--train" ]; then
  for p in lab farm; do
    render "${p}_s3" 3 "$p" --resolution=640x480
    render "${p}_s3_960" 3 "$p" --resolution=960x720
  done
  "$bin/camera_train" --dataset "$work/lab_s3" --dataset "$work/farm_s3" --dataset "$work/lab_s3_960" \
    --dataset "$work/farm_s3_960" -o "$here/models/learned_field.pbtxt" > "$work/train.log"
  tail -1 "$work/train.log"
fi
# shellcheck disable=SC2086
"$bin/camera_separation" $tables --model "$here/models/learned_field.pbtxt" \
  --model "$here/models/learned_sim.pbtxt" -o "$work/separation.md" > /dev/null
echo "table: $work/separation.md"
