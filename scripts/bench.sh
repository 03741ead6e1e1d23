#!/usr/bin/env bash
# Runs every Google Benchmark of the project (after setup and build) and prints one table of
# medians. Options: --repetitions N (default 5), --filter REGEX (benchmark names).
# Run on an otherwise idle machine: the figures are wall and CPU time of one core.
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${ASPARAGUS_BUILD_DIR:-$top/build}
repetitions=5
filter=.
while [ $# -gt 0 ]; do
  case "$1" in
    --repetitions) repetitions=$2; shift 2 ;;
    --filter) filter=$2; shift 2 ;;
    *) echo "bench: unknown option $1" >&2; exit 2 ;;
  esac
done
"$top/scripts/setup.sh" >/dev/null
echo "Machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); load average $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-16s %-62s %12s %12s\n' binary benchmark "median wall" "median cpu"
for b in "$build"/bin/*_bench; do
  name=$(basename "$b")
  # JSON, one field per line: the CSV reporter refuses benchmarks with different counters.
  "$b" --benchmark_repetitions="$repetitions" --benchmark_report_aggregates_only=true \
       --benchmark_filter="$filter" --benchmark_format=json 2>/dev/null |
    awk -v bin="$name" '
      function value(line) { sub(/^[^:]*: */, "", line); gsub(/[",]/, "", line); return line }
      /"run_name":/ { run = value($0) }
      /"aggregate_name":/ { agg = value($0) }
      /"real_time":/ { real = value($0) }
      /"cpu_time":/ { cpu = value($0) }
      /"time_unit":/ { unit = value($0) }
      /^    }/ { if (agg == "median") printf "%-16s %-62s %9.3f %-2s %9.3f %-2s\n", bin, run, real, unit, cpu, unit; agg = "" }'
done
