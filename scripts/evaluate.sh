#!/usr/bin/env bash
# The evaluation of record (docs/EVALUATION.md): the main job in lockstep pacing, so that the
# machine's load cannot change a figure, over long beds of the evaluation seeds of
# deploy/eval/seeds.txt (never the tuning seeds), for each preset and speed; eval_table pools the
# runs of a row and prints the tables. Each bed is rendered once (out/datasets/, keyed by the
# simulator's version). --help lists the options; options after -- go to deploy/run_system.sh.
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}
presets="lab farm"
speeds="1.0 1.5 2.0"
length_m=10
resolution=960x720
out=$top/out/eval
tag=""
seeds_file=$top/deploy/eval/seeds.txt
extra=()

usage() {
  cat <<USAGE
usage: scripts/evaluate.sh [options] [-- run_system.sh options]
  --presets "lab farm"       presets to drive (default "$presets")
  --speeds "1.0 1.5 2.0"     rig speeds, m/s (default "$speeds")
  --length-m M               bed driven per seed (default $length_m)
  --resolution WxH           camera resolution (default $resolution)
  --tag NAME                 a suffix of the rows and run folders (for example "odometry off")
  --seeds-file FILE          the seeds (default deploy/eval/seeds.txt; its evaluation lines)
  --out DIR                  run folders (default out/eval)
Prints the Markdown tables of docs/EVALUATION.md. Example rows beside the default ones:
  scripts/evaluate.sh --speeds 1.5 --tag "odometry off" -- --odometry off
  scripts/evaluate.sh --speeds 1.5 --tag "rig as drawn, online calibration" -- --rig-perturbation 1
USAGE
}

while [ $# -gt 0 ]; do
  case "$1" in
    --presets) presets=$2; shift 2 ;;
    --speeds) speeds=$2; shift 2 ;;
    --length-m) length_m=$2; shift 2 ;;
    --resolution) resolution=$2; shift 2 ;;
    --tag) tag=$2; shift 2 ;;
    --seeds-file) seeds_file=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --help|-h) usage; exit 0 ;;
    --) shift; extra=("$@"); break ;;
    *) echo "evaluate: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
[ -f "$seeds_file" ] || { echo "evaluate: no seeds file $seeds_file" >&2; exit 2; }

# The evaluation seeds of a preset, one per line (ranges A-B expanded).
seeds_of() {
  awk -v p="$1" '$1 == "evaluation" && $2 == p { print $3 }' "$seeds_file" | tr ',' '\n' |
    awk -F- 'NF == 2 { for (s = $1; s <= $2; ++s) print s; next } NF == 1 && $1 != "" { print $1 }'
}

"$top/scripts/setup.sh" >/dev/null
mkdir -p "$out"
suffix=${tag:+_$(echo "$tag" | tr -c 'a-zA-Z0-9\n' '_')}
rows=()
for preset in $presets; do
  seeds=$(seeds_of "$preset")
  [ -n "$seeds" ] || { echo "evaluate: no evaluation seeds for $preset in $seeds_file" >&2; exit 2; }
  for speed in $speeds; do
    name="$preset, $speed m/s${tag:+, $tag}"
    files=()
    for seed in $seeds; do
      run=$out/${preset}_${speed}_seed${seed}${suffix}
      echo "evaluate: $name, seed $seed -> $run" >&2
      if ! "$top/deploy/run_system.sh" --build "$build" --pace lockstep --preset "$preset" --speed "$speed" \
          --seed "$seed" --length-m "$length_m" --resolution "$resolution" --out "$run" "${extra[@]}" \
          > "$run.log" 2>&1; then
        echo "evaluate: the run failed, see $run.log" >&2
        exit 1
      fi
      files+=("$run/evaluation.json")
    done
    rows+=(--row "$name" "${files[@]}")
  done
done
"$build/bin/eval_table" --confusion --by-lean "${rows[@]}"
