#!/usr/bin/env bash
# Every command of the project behaves alike (issue 30): `--help` prints its usage and exits 0; an
# unknown option and a lone trailing option that needs a value are named, with exit code 2.
# Usage: commands_test.sh BIN_DIR
set -u
bin=$1
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# command, then an option that takes a value ("-" for none)
commands="
asparagus_bridge --port
asparagus_top --domain
bridge_load --seconds
calib_dataset_eval --dataset
calib_intrinsics --images
calib_node -
calib_perturb_rig --rig
camera_map --method
camera_node -
camera_separation --frames
camera_train --frames
config_check -
eval_budget --bump-tilt-deg
eval_table --row
fusion_calibrate --preset
fusion_node -
fusion_sim_eval --preset
monitor --dataset
recorder --out
replay --rate
sim_gige_rate --cameras
sim_odometry --dataset
sim_render --seed
sim_serve --rate-hz
supervisor -
tracker_ego_motion_eval --preset
tracker_node -
"
while read -r command flag; do
  [ -n "$command" ] || continue
  [ -x "$bin/$command" ] || { fail "$command: not built"; continue; }
  out=$(timeout 20 "$bin/$command" --help 2>&1); code=$?
  [ "$code" -eq 0 ] || fail "$command --help: exit code $code"
  echo "$out" | grep -qi "usage" || fail "$command --help: no usage printed"
  out=$(timeout 20 "$bin/$command" --no-such-option 2>&1); code=$?
  [ "$code" -eq 2 ] || fail "$command --no-such-option: exit code $code, expected 2"
  if [ "$flag" != "-" ]; then
    out=$(timeout 20 "$bin/$command" "$flag" 2>&1); code=$?
    [ "$code" -eq 2 ] || fail "$command $flag (no value): exit code $code, expected 2"
    echo "$out" | grep -qF -- "$flag" || fail "$command $flag (no value): the message does not name $flag: $out"
  fi
done <<< "$commands"
# --lock-memory (deploy/README.md, "Real time"): as root (CAP_IPC_LOCK) the lock holds and the node
# goes on to its configuration (exit 2 for a missing file); as an unprivileged user under an 8 MiB
# RLIMIT_MEMLOCK it is refused, naming the limit (exit 1).
for node in camera_node fusion_node tracker_node calib_node; do
  out=$(timeout 20 "$bin/$node" --lock-memory /nonexistent.pbtxt 2>&1); code=$?
  [ "$code" -eq 2 ] && echo "$out" | grep -qF "cannot open the configuration file" ||
    fail "$node --lock-memory as root: exit code $code: $out"
  out=$(prlimit --memlock=8388608:8388608 setpriv --reuid=65534 --regid=65534 --clear-groups \
        timeout 20 "$bin/$node" --lock-memory /nonexistent.pbtxt 2>&1); code=$?
  [ "$code" -eq 1 ] && echo "$out" | grep -qF "cannot lock its memory (--lock-memory): Cannot allocate memory; RLIMIT_MEMLOCK is 8192 KiB" ||
    fail "$node --lock-memory unprivileged: exit code $code: $out"
done
# No command is forgotten: every executable built is listed above, or is a test, a benchmark or a
# test's helper process.
helpers="interop_publisher ros2_listen camera_stream_client"
for path in "$bin"/*; do
  name=$(basename "$path")
  [ -x "$path" ] && [ -f "$path" ] || continue
  case "$name" in *_test | *_bench) continue ;; esac
  case " $helpers " in *" $name "*) continue ;; esac
  echo "$commands" | grep -q "^$name " || fail "$name: built but not checked here (add it to the list)"
done
[ "$failures" -eq 0 ] && echo "every command: --help exits 0, a bad option exits 2 naming it"
exit $((failures > 0))
