#!/bin/sh
# The separation table of camera_node/README.md in one command:
#   camera_node/tools/separation_table.sh <build dir> [work dir] [--train]
# Renders (once; kept in the work dir) every simulator preset that has spears at 640x480,
# 3 cameras, 12 frames 0.3 m apart (--rate=5), with labels: held-out seed 5 for the table, seed 3
# for training. --train refits camera_node/models/learned_field.pbtxt on the training presets
# (lab, farm, field, field_warm, field_cold, field_srgb: field_sun, field_wet and field_jpeg are
# never trained on). Writes the table to <work dir>/separation.md.
set -eu
build=${1:?usage: separation_table.sh <build dir> [work dir] [--train]}
work=${2:-/tmp/camera_separation}
here=$(cd "$(dirname "$0")/.." && pwd)
bin=$build/bin
mkdir -p "$work"
all="lab farm field field_warm field_cold field_sun field_wet field_srgb field_jpeg"
train="lab farm field field_warm field_cold field_srgb"
render() {  # name seed preset [options]
  name=$1 seed=$2 preset=$3; shift 3
  [ -f "$work/$name/truth.pbtxt" ] || "$bin/sim_render" --out="$work/$name" --preset="$preset" \
    --seed="$seed" --resolution=640x480 --frames=12 --rate=5 --labels --threads=2 "$@" > /dev/null 2>&1
}
tables=""
for p in $all; do
  render "${p}_s5" 5 "$p"
  tables="$tables --dataset $p=$work/${p}_s5"
done
render farm_dim_warm_s6 6 farm --exposure=0.6 --daylight=0.6 --colour-temperature=3500
tables="$tables --dataset farm_dim_warm=$work/farm_dim_warm_s6"
if [ "${3:-}" = "--train" ]; then
  sets=""
  for p in $train; do
    render "${p}_s3" 3 "$p"
    sets="$sets --dataset $work/${p}_s3"
  done
  # shellcheck disable=SC2086
  "$bin/camera_train" $sets -o "$here/models/learned_field.pbtxt"
fi
# shellcheck disable=SC2086
"$bin/camera_separation" $tables --model "$here/models/learned_field.pbtxt" \
  --model "$here/models/learned_sim.pbtxt" -o "$work/separation.md"
echo "table: $work/separation.md"
