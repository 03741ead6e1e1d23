#!/usr/bin/env bash
# The systemd units of deploy/systemd parse without a warning (systemd-analyze verify), their
# opt-in real-time lines uncommented too, and every node's unit locks its memory where the node
# is latency-critical. The units name /usr/local/bin; here they run the build's executables.
# Usage: systemd_units_test.sh SOURCE_DIR BIN_DIR
set -u
src=$1 bin=$2
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

for unit in "$src"/deploy/systemd/*.service; do
  name=$(basename "$unit")
  # A template is verified as one instance of it.
  case "$name" in *@.service) name=${name/@./@cam0.} ;; esac
  sed -e "s#/usr/local/bin/#$bin/#" -e "s#/usr/bin/fast-discovery-server#/bin/true#" \
      -e 's/^#\(CPUAffinity\|CPUSchedulingPolicy\|CPUSchedulingPriority\)=/\1=/' "$unit" > "$dir/$name"
  out=$(timeout 60 systemd-analyze verify "$dir/$name" 2>&1) || fail "$name: systemd-analyze verify failed: $out"
  [ -z "$out" ] || fail "$name: $out"
done
for node in camera@ fusion tracker; do
  unit=$src/deploy/systemd/asparagus-$node.service
  grep -q '^ExecStart=.* --lock-memory ' "$unit" || fail "$unit: the node does not lock its memory"
  grep -q '^LimitMEMLOCK=infinity$' "$unit" || fail "$unit: no LimitMEMLOCK=infinity for --lock-memory"
done
[ "$failures" -eq 0 ] && echo "every unit verifies, its real-time lines too"
exit $((failures > 0))
