#!/bin/sh
# Regenerates the separation table of camera_node/README.md in one command:
#   camera_node/tools/separation_table.sh <build dir> [work dir] [--train]
# Renders held-out test sequences (seeds 5, 6; 640x480, 12 frames, 3 cameras) with sim_render,
# optionally retrains the LEARNED model on seed-3 sequences (--train writes
# camera_node/models/learned_sim.pbtxt), and writes the table to <work dir>/separation.md.
set -eu
build=${1:?usage: separation_table.sh <build dir> [work dir] [--train]}
work=${2:-/tmp/camera_separation}
here=$(cd "$(dirname "$0")/.." && pwd)
bin=$build/bin
mkdir -p "$work"
render_as() { name=$1; shift; "$bin/sim_render" --out="$work/$name" --resolution=640x480 --frames=12 --labels --threads=2 "$@" > /dev/null; }
render_as lab_test --preset=lab --seed=5
render_as farm_test --preset=farm --seed=5
render_as farm_dim_warm --preset=farm --seed=6 --exposure=0.6 --daylight=0.6 --colour-temperature=3500
if [ "${3:-}" = "--train" ]; then
  render_as lab --preset=lab --seed=3
  render_as farm --preset=farm --seed=3
  "$bin/camera_train" --dataset "$work/lab" --dataset "$work/farm" -o "$here/models/learned_sim.pbtxt"
fi
"$bin/camera_separation" --dataset lab="$work/lab_test" --dataset farm="$work/farm_test" \
  --dataset farm_dim_warm="$work/farm_dim_warm" --model "$here/models/learned_sim.pbtxt" \
  -o "$work/separation.md"
echo "table: $work/separation.md"
