#!/usr/bin/env bash
# The whole system on one machine, on the simulated bed: the simulator serves N GigE Vision
# cameras, one camera_node per camera, fusion_node, tracker_node and calib_node run as separate processes over
# DDS under the supervisor (with the vehicle's odometry from the simulator), and the monitor ends the run with a summary and a picture of the bed.
# Everything runs in a private network namespace with a private /dev/shm (the simulated cameras need
# their own loopback addresses, and no other run's DDS traffic can mix in, not even through Fast
# DDS's shared memory). Needs root (or CAP_SYS_ADMIN).
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

build=$top/build
preset=lab
speed=1.5
cameras=3
resolution=960x720
length_m=3
seed=1
out=$top/out/run
domain=42
rig_perturbation=""
calib_state=""
rate_hz=""
pace=realtime
dataset=""
odometry=on
bridge_port=8765

usage() {
  cat <<USAGE
usage: scripts/run.sh [options]     (deploy/run_system.sh --build DIR [options])
  --preset lab|farm     simulated bed (default $preset)
  --speed M_PER_S       rig speed, 0.3-2.5 (default $speed)
  --cameras N           number of cameras (default $cameras)
  --resolution WxH      camera resolution (default $resolution; the simulator renders about
                        1.5 camera frames per second per core at 2048x1536, so the bed is
                        rendered once beforehand and kept in out/datasets/)
  --length-m M          stretch of bed to drive over (default $length_m)
  --rate-hz R           trigger rate the cameras are served at (default: the rig's, 55 Hz); the
                        bed then passes at speed * R / rig rate, with the same frames
  --seed N              scene seed (default $seed)
  --out DIR             where the configs, logs, summary and picture go (default out/run)
  --rig-perturbation S  the nodes start from the true rig with every camera displaced by 1.5 deg
                        and 10 mm (seed S, calib_perturb_rig), as from the rig drawing; calib_node
                        is given the measured cam0-cam2 baseline and corrects them
  --calib-state FILE    calib_node's state file (default in --out, so a fresh start): a
                        calibration persisted there by an earlier run is published at start
  --pace realtime|lockstep
                        realtime (default): the cameras trigger on the wall clock, as on the
                        harvester, and the latencies are measured; lockstep: each trigger fires
                        once every process has finished the one before, so the outputs do not
                        depend on the machine's load (deploy/README.md, "Pacing")
  --dataset DIR         run on this dataset (docs/DATASET_FORMAT.md, any renderer or recording)
                        instead of rendering one; --preset, --seed, --speed, --cameras,
                        --resolution and --length-m then do not apply
  --odometry on|off|slip|worn
                        the wheel odometry sim_odometry publishes: on (default: noise, 5-20 ms
                        late, 50 Hz), off (no odometry: the tracker's flow alone), slip (on, plus
                        wheel-slip bursts of 5-20 % for 0.2-1 s, one every 2 s on average), worn
                        (on, plus a scale error of +2 % and a bias of 0.01 m/s)
USAGE
}

while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --preset) preset=$2; shift 2 ;;
    --speed) speed=$2; shift 2 ;;
    --cameras) cameras=$2; shift 2 ;;
    --resolution) resolution=$2; shift 2 ;;
    --length-m) length_m=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --rig-perturbation) rig_perturbation=$2; shift 2 ;;
    --calib-state) calib_state=$2; shift 2 ;;
    --rate-hz) rate_hz=$2; shift 2 ;;
    --pace) pace=$2; shift 2 ;;
    --dataset) dataset=$2; shift 2 ;;
    --odometry) odometry=$2; shift 2 ;;
    --help|-h) usage; exit 0 ;;
    *) echo "run_system: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
done
case "$resolution" in *x*) ;; *) echo "run_system: --resolution must be WxH, got '$resolution'" >&2; exit 2 ;; esac
case "$pace" in realtime|lockstep) ;; *) echo "run_system: --pace must be realtime or lockstep, got '$pace'" >&2; exit 2 ;; esac
case "$odometry" in
  on) odometry_args="" ;;
  off) odometry_args="" ;;
  slip) odometry_args=', "--slip-bursts-per-s", "0.5"' ;;
  worn) odometry_args=', "--scale-error", "0.02", "--bias-m-s", "0.01"' ;;
  *) echo "run_system: --odometry must be on, off, slip or worn, got '$odometry'" >&2; exit 2 ;;
esac
serve_rate=""
if [ -n "$rate_hz" ]; then
  [[ "$rate_hz" =~ ^[0-9]+(\.[0-9]+)?$ ]] && awk -v r="$rate_hz" 'BEGIN { exit !(r > 0 && r <= 1000) }' ||
    { echo "run_system: --rate-hz must be a rate in (0, 1000] Hz, got '$rate_hz'" >&2; exit 2; }
  serve_rate=", \"--rate-hz\", \"$rate_hz\""
fi
[ "$(id -u)" -eq 0 ] || { echo "run_system: needs root for its private network namespace" >&2; exit 2; }

bin=$build/bin
if [ -n "$dataset" ]; then
  # Before any process starts: a dataset another renderer or a recording made is checked whole.
  "$bin/config_check" dataset "$dataset" >/dev/null || exit 2
else
  frames=$(awk -v l="$length_m" -v v="$speed" 'BEGIN { n = int(l / v * 55 + 0.5); if (n < 20) n = 20; print n }')
  # Cached under the simulator's version: rendered again when the simulator changes.
  dataset=$top/out/datasets/${preset}_seed${seed}_${speed}mps_${cameras}cam_${resolution}_${frames}f_$("$bin/sim_render" --version)
  if [ ! -f "$dataset/truth.pbtxt" ]; then
    echo "Rendering the simulated bed once: $preset, $length_m m at $speed m/s, $cameras cameras at $resolution ($frames frames)..."
    rm -rf "$dataset"
    "$bin/sim_render" --out="$dataset" --preset="$preset" --seed="$seed" --cameras="$cameras" \
      --resolution="$resolution" --speed="$speed" --frames="$frames" --threads="$(nproc)"
  fi
fi

rm -rf "$out"
mkdir -p "$out/config" "$out/logs"
cfg=$out/config
profiles="profiles_file: \"$top/deploy/dds/qos.xml\" profiles_file: \"$top/deploy/dds/single_host.xml\""
"$bin/sim_serve" --print-rig --pace "$pace" "$dataset" > "$cfg/rig.pbtxt"
ids=$(sed -n 's/^  id: "\(.*\)"$/\1/p' "$cfg/rig.pbtxt")
calib_baseline=""
if [ -n "$rig_perturbation" ]; then
  mv "$cfg/rig.pbtxt" "$cfg/rig_true.pbtxt"
  calib_baseline=$("$bin/calib_perturb_rig" --rig "$cfg/rig_true.pbtxt" --out "$cfg/rig.pbtxt" \
    --seed "$rig_perturbation" --baseline cam0,cam2 | sed -n 's/^baseline_m //p')
fi
[ -n "$calib_state" ] || calib_state=$out/state/calibration.pbtxt

# The nodes' configurations: the shipped ones with this run's rig, domain and single-host transport.
for node in fusion_node tracker_node; do
  sed -e "s|^rig_file: .*|rig_file: \"rig.pbtxt\"|" -e "s|^dds {.*|dds { domain_id: $domain $profiles }|" \
    -e "s|^diagnostics_rate_hz: .*|diagnostics_rate_hz: 2|" "$top/deploy/config/$node.pbtxt" > "$cfg/$node.pbtxt"
done
# calib_node runs at the lowest priority (its solves take seconds of CPU, the frame path must not
# wait) and keeps its state in the run's folder (or --calib-state); features come at 5 Hz (as
# deployed: 2 Hz gives too little overlap), and solve_rate_hz 2 lets every one of them in (the node
# feeds at most solve_rate_hz * instants_per_solve instants per second).
sed -e "s|^rig_file: .*|rig_file: \"rig.pbtxt\"|" -e "s|^dds {.*|dds { domain_id: $domain $profiles }|" \
  -e "s|^diagnostics_rate_hz: .*|diagnostics_rate_hz: 2|" -e "s|^state_file: .*|state_file: \"$calib_state\"|" \
  -e "s|^solve_rate_hz: .*|solve_rate_hz: 2|" "$top/deploy/config/calib_node.pbtxt" > "$cfg/calib_node.pbtxt"
[ -z "$calib_baseline" ] || sed -i "s|^solve {|solve {\n  baseline_m: $calib_baseline|" "$cfg/calib_node.pbtxt"
# Lockstep: every node waits for every input of every instant (deploy/README.md, "Pacing").
if [ "$pace" = lockstep ]; then
  for f in "$cfg"/fusion_node.pbtxt "$cfg"/tracker_node.pbtxt "$cfg"/calib_node.pbtxt; do echo "pacing: LOCKSTEP" >> "$f"; done
fi
[ "$odometry" = off ] || echo "odometry_node: \"sim_odometry\"" >> "$cfg/tracker_node.pbtxt"
# A process restarted after a crash must receive again: the tracker, the cameras, calib_node and, in
# lockstep, fusion listen on UDP and send over shared memory (deploy/dds/single_host_udp_in.xml says
# why). In realtime fusion listens on shared memory, the tiles' fastest path.
listen_on_udp() { sed -i "s|$top/deploy/dds/single_host.xml|$top/deploy/dds/single_host_udp_in.xml|" "$1"; }
# A restarted tracker goes on from its checkpoint (tracker_node/README.md).
echo "checkpoint_file: \"$out/state/tracker.checkpoint\"" >> "$cfg/tracker_node.pbtxt"
listen_on_udp "$cfg/tracker_node.pbtxt"
listen_on_udp "$cfg/calib_node.pbtxt"
# A restarted fusion_node skips the instants it published (fusion_node/README.md, "Crash survival");
# a lockstep run may wait on a solve for minutes, hence the state's age.
echo "state_file: \"$out/state/fusion.state\"" >> "$cfg/fusion_node.pbtxt"
echo "state_max_age_s: 3600" >> "$cfg/fusion_node.pbtxt"
[ "$pace" = realtime ] || listen_on_udp "$cfg/fusion_node.pbtxt"
supervised=""
for id in $ids; do
  sed -e "s|^rig_file: .*|rig_file: \"rig.pbtxt\"|" -e "s|^camera_id: .*|camera_id: \"$id\"|" \
    -e "s|^dds {.*|dds { domain_id: $domain $profiles }|" \
    -e "s|^classifier_file: .*|classifier_file: \"$top/camera_node/models/learned_field.pbtxt\"|" \
    -e "s|^diagnostics_rate_hz: .*|diagnostics_rate_hz: 2|" -e "s|^features_rate_hz: .*|features_rate_hz: 5|" \
    "$top/deploy/config/camera_node.pbtxt" > "$cfg/camera_node-$id.pbtxt"
  [ "$pace" = realtime ] || printf 'pacing: LOCKSTEP\ncalibrator_node: "calib_node"\n' >> "$cfg/camera_node-$id.pbtxt"
  listen_on_udp "$cfg/camera_node-$id.pbtxt"
  supervised+="process { name: \"camera_node/$id\" argv: [\"$bin/camera_node\", \"$cfg/camera_node-$id.pbtxt\"] restart: true log_file: \"$out/logs/camera_node-$id.log\" wait_for_file: \"$out/cameras.ready\" }
"
done
for f in "$cfg"/*.pbtxt; do
  case "$(basename "$f")" in
    rig.pbtxt|rig_true.pbtxt) "$bin/config_check" rig "$f" >/dev/null ;;
    camera_node-*) "$bin/config_check" camera_node "$f" >/dev/null ;;
    *) "$bin/config_check" "$(basename "$f" .pbtxt)" "$f" >/dev/null ;;
  esac
done

dds_args="\"--domain\", \"$domain\", \"--profiles\", \"$top/deploy/dds/qos.xml,$top/deploy/dds/single_host.xml\""
if [ "$pace" = lockstep ]; then
  # A calibration solve takes 30-70 s on a loaded 2-core machine: sim_serve's 60 s default would
  # fire a trigger early (a stall) and the run would no longer be reproducible.
  serve_args="\"--pace\", \"lockstep\", $dds_args, \"--lockstep-calib\", \"--lockstep-wait\", \"monitor\", \"--stall-timeout-s\", \"900\""
  [ "$odometry" = off ] || serve_args+=", \"--lockstep-odometry\", \"sim_odometry\""
else
  serve_args="\"--wall-clock-stamps\", \"$out/stamps.txt\", \"--loop\", \"--start-together\"$serve_rate"
fi
odometry_process=""
[ "$odometry" = off ] || odometry_process="process { name: \"sim_odometry\" argv: [\"$bin/sim_odometry\", \"--dataset\", \"$dataset\", \"--stamps\", \"$out/stamps.txt\", \"--pace\", \"$pace\", $dds_args$odometry_args] restart: true log_file: \"$out/logs/sim_odometry.log\" }"
cat > "$cfg/supervisor.pbtxt" <<SUP
process { name: "sim_serve" argv: ["$bin/sim_serve", "$dataset", $serve_args, "--ready-file", "$out/cameras.ready"] restart: true log_file: "$out/logs/sim_serve.log" }
$odometry_process
process { name: "fusion_node" argv: ["$bin/fusion_node", "$cfg/fusion_node.pbtxt"] restart: true log_file: "$out/logs/fusion_node.log" }
process { name: "tracker_node" argv: ["$bin/tracker_node", "$cfg/tracker_node.pbtxt"] restart: true log_file: "$out/logs/tracker_node.log" }
process { name: "calib_node" argv: ["nice", "-n", "19", "$bin/calib_node", "$cfg/calib_node.pbtxt"] restart: true log_file: "$out/logs/calib_node.log" }
$supervised
process { name: "asparagus_bridge" argv: ["$bin/asparagus_bridge", $dds_args, "--port", "$bridge_port", "--rig", "$cfg/rig.pbtxt"] restart: true log_file: "$out/logs/asparagus_bridge.log" }
process { name: "monitor" argv: ["$bin/monitor", "--dataset", "$dataset", "--stamps", "$out/stamps.txt", "--pace", "$pace", $dds_args, "--out", "$out"] restart: false }
done_when_exits: "monitor"
restart_backoff_s: 0.5
max_backoff_s: 5
stop_timeout_s: 15
SUP

addresses=""
i=2
for id in $ids; do addresses+="ip addr add 127.0.0.$i/32 dev lo; "; i=$((i + 1)); done
echo "Starting the system (logs in $out/logs)"
# The live view (monitoring/README.md) listens in the run's network namespace; this process's own.
echo "Live view: http://127.0.0.1:$bridge_port/ (Foxglove: ws://127.0.0.1:$bridge_port) in the run's namespace:" \
  "nsenter --net=/proc/$$/ns/net --mount=/proc/$$/ns/mnt chromium --no-sandbox http://127.0.0.1:$bridge_port/"
# A private /dev/shm as well: Fast DDS's shared memory would otherwise join runs of the same domain
# on this machine across network namespaces.
exec unshare --net --mount --propagation private bash -c "mount -t tmpfs -o size=2g,mode=1777 asparagus-shm /dev/shm && ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo; $addresses exec '$bin/supervisor' '$cfg/supervisor.pbtxt'"
