#!/usr/bin/env bash
# The system as several onboard computers on one machine: each "host" is a network namespace with
# its own /dev/shm (a tmpfs in its own mount namespace, so no shared memory crosses hosts) and
# hostname, and the nodes talk DDS over UDP only (deploy/dds/multi_host_udp.xml, or
# discovery_server.xml with a Fast DDS discovery server on the central host).
#
#   central    10.200.0.1    fusion_node, tracker_node, sim_odometry, monitor
#                            (+ fast-discovery-server with --discovery server)
#   cam<i>     10.200.0.11+i camera_node of camera i; its GigE link: 10.201.0.101+i
#   switch     -             a bridge joining the hosts' eth0 (the vehicle's Ethernet switch)
#   cameras    10.201.0.1+i  sim_serve: the GigE Vision cameras, camera i wired point-to-point
#                            to host cam<i> only (one server, so all cameras share one trigger)
#
# --single-host runs the same processes in one namespace with single_host.xml (shared memory), for
# comparison. --record FILE records every topic of the run (a recorder on the central host);
# --replay FILE runs no cameras: a host "replay" (10.200.0.50) replays the recording's inputs of
# fusion and the tracker into fusion_node and tracker_node on the central host in lockstep, and a
# recorder there records their outputs to outputs.mcap. --record-frames DIR has each camera node
# record its raw frames to DIR/<camera id>.mcap; --replay FILE --replay-frames DIR runs camera
# nodes on the camera hosts that take those frames as their source (no sim_serve, no sim_odometry),
# the replay feeds them FILE's triggers, odometry and odometry progress, and outputs.mcap also holds
# their tiles. The monitor writes summary.txt, evaluation.json and bed.png to --out. Namespaces,
# links and addresses exist only while the script runs (removed on exit, error or Ctrl-C). Needs
# root (network namespaces) and iproute2 / util-linux. See deploy/README.md.
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

build=$top/build
preset=lab
speed=1.5
cameras=3
resolution=640x480
length_m=2
seed=1
out=$top/out/multihost
dataset=""
discovery=multicast
single_host=0
domain=42
timeout_s=120
rate_hz=""
pace=realtime
record=""
replay=""
record_frames=""
replay_frames=""
replay_topics=""
loss_percent=0
link_mbit=0
mtu=9000

usage() {
  cat <<USAGE
usage: deploy/run_multihost.sh [options]
  --build DIR           build tree with bin/ (default $build)
  --single-host         everything in one namespace over shared memory (the reference)
  --discovery multicast|server
                        multi-host discovery: SPDP multicast (default) or a Fast DDS discovery
                        server on the central host (deploy/dds/discovery_server.xml)
  --dataset DIR         the rendered bed; rendered there when it has no truth.pbtxt (default:
                        out/datasets/<preset, seed, speed, cameras, resolution, frames>)
  --preset lab|farm     simulated bed (default $preset)
  --speed M_PER_S       rig speed (default $speed)
  --cameras N           number of cameras = camera hosts (default $cameras)
  --resolution WxH      camera resolution (default $resolution)
  --length-m M          stretch of bed (default $length_m)
  --seed N              scene seed (default $seed)
  --rate-hz R           trigger rate sim_serve serves the bed at (default: the rig's, 55 Hz)
  --pace realtime|lockstep
                        lockstep: each trigger fires once every process on every host has
                        finished the one before (deploy/README.md, "Pacing"); sim_serve then
                        joins the hosts' network to hear their progress
  --domain N            DDS domain id (default $domain)
  --timeout-s S         bound on the run after the render (default $timeout_s)
  --record FILE         also record every topic of the run to FILE (MCAP, recording/README.md);
                        in lockstep, trigger 0 waits for the recorder
  --replay FILE         no cameras: replay FILE's --replay-topics from host "replay" into
                        fusion_node and tracker_node (needs --pace lockstep); their hypotheses,
                        tracks and targets are recorded to outputs.mcap in --out
  --replay-topics LIST  the topics replayed (default rt/asparagus/ground_tiles,rt/asparagus/triggers,
                        rt/asparagus/odometry,rt/asparagus/progress; with --replay-frames no tiles)
  --record-frames DIR   each camera node also records its raw frames to DIR/<camera id>.mcap
  --replay-frames DIR   with --replay: camera nodes on the camera hosts take their frames from
                        DIR/<camera id>.mcap (rig.proto RecordingSource) and are fed the
                        recording's triggers; their tiles go to outputs.mcap too
  --loss-percent P      the switch drops P % of the IPv4 packets it forwards between hosts (every
                        Ethernet frame alike, 0-100 in steps of 0.1; nftables, Debian's nftables);
                        the count dropped goes to logs/loss.txt. Not with --single-host
  --link-mbit N         each host's cable carries at most N Mbit/s each way (1000: Gigabit
                        Ethernet; default 0: unlimited): tiles sent together queue, as on a real
                        link (tc's tbf; the queue holds 50 ms of the rate, then drops; each
                        queue's counts go to logs/links.txt). The cameras' own GigE cables are
                        not limited. Not with --single-host
  --mtu N               MTU of the hosts' network, 1280-9000 (default $mtu: jumbo frames, which
                        multi_host_udp.xml's 8900-byte datagrams need to travel unfragmented)
  --out DIR             configs per host, logs, summary.txt, evaluation.json, bed.png
                        (default out/multihost)
USAGE
}

die() { echo "run_multihost: $*" >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --single-host) single_host=1; shift ;;
    --discovery) discovery=$2; shift 2 ;;
    --dataset) dataset=$2; shift 2 ;;
    --preset) preset=$2; shift 2 ;;
    --speed) speed=$2; shift 2 ;;
    --cameras) cameras=$2; shift 2 ;;
    --resolution) resolution=$2; shift 2 ;;
    --length-m) length_m=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --domain) domain=$2; shift 2 ;;
    --rate-hz) rate_hz=$2; shift 2 ;;
    --pace) pace=$2; shift 2 ;;
    --timeout-s) timeout_s=$2; shift 2 ;;
    --record) record=$2; shift 2 ;;
    --replay) replay=$2; shift 2 ;;
    --replay-topics) replay_topics=$2; shift 2 ;;
    --record-frames) record_frames=$2; shift 2 ;;
    --replay-frames) replay_frames=$2; shift 2 ;;
    --loss-percent) loss_percent=$2; shift 2 ;;
    --link-mbit) link_mbit=$2; shift 2 ;;
    --mtu) mtu=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --help|-h) usage; exit 0 ;;
    *) usage >&2; die "unknown option $1" ;;
  esac
done
case "$resolution" in *x*) ;; *) die "--resolution must be WxH, got '$resolution'" ;; esac
case "$discovery" in multicast|server) ;; *) die "--discovery must be multicast or server, got '$discovery'" ;; esac
case "$pace" in realtime|lockstep) ;; *) die "--pace must be realtime or lockstep, got '$pace'" ;; esac
case "$cameras" in [1-9]|[1-8][0-9]) ;; *) die "--cameras must be 1..89, got '$cameras'" ;; esac
[[ "$mtu" =~ ^[0-9]{4}$ ]] && [ "$mtu" -ge 1280 ] && [ "$mtu" -le 9000 ] || die "--mtu must be 1280-9000, got '$mtu'"
[[ "$loss_percent" =~ ^[0-9]{1,3}(\.[0-9])?$ ]] || die "--loss-percent must be 0-100 in steps of 0.1, got '$loss_percent'"
loss_permille=$((10#${loss_percent%.*} * 10 + 10#$([[ "$loss_percent" == *.* ]] && echo "${loss_percent#*.}" || echo 0)))
[ "$loss_permille" -le 1000 ] || die "--loss-percent must be 0-100, got '$loss_percent'"
[ "$loss_permille" -eq 0 ] || [ "$single_host" -eq 0 ] || die "--loss-percent needs the hosts' network (not --single-host)"
command -v nft >/dev/null || [ "$loss_permille" -eq 0 ] || die "--loss-percent needs nft (apt-get install nftables)"
[[ "$link_mbit" =~ ^[0-9]{1,6}$ ]] && [ "$((10#$link_mbit))" -le 100000 ] ||
  die "--link-mbit must be 0 (unlimited) to 100000 Mbit/s, got '$link_mbit'"
link_mbit=$((10#$link_mbit))
[ "$link_mbit" -eq 0 ] || [ "$single_host" -eq 0 ] || die "--link-mbit needs the hosts' network (not --single-host)"
if [ -n "$replay" ]; then
  [ "$pace" = lockstep ] || die "--replay needs --pace lockstep"
  [ -z "$record" ] || die "--replay and --record do not go together (the replay records the outputs)"
  [ -f "$replay" ] || die "--replay: no file $replay"
  replay=$(cd "$(dirname "$replay")" && pwd)/$(basename "$replay")
fi
if [ -n "$replay_frames" ]; then
  [ -n "$replay" ] || die "--replay-frames needs --replay FILE (its triggers and odometry)"
  [ -d "$replay_frames" ] || die "--replay-frames: no folder $replay_frames"
  replay_frames=$(cd "$replay_frames" && pwd)
  replay_topics=${replay_topics:-rt/asparagus/triggers,rt/asparagus/odometry,rt/asparagus/progress}
fi
replay_topics=${replay_topics:-rt/asparagus/ground_tiles,rt/asparagus/triggers,rt/asparagus/odometry,rt/asparagus/progress}
if [ -n "$record_frames" ]; then
  [ -z "$replay" ] || die "--record-frames and --replay do not go together"
  mkdir -p "$record_frames"
  record_frames=$(cd "$record_frames" && pwd)
fi
if [ -n "$record" ]; then
  mkdir -p "$(dirname "$record")"
  record=$(cd "$(dirname "$record")" && pwd)/$(basename "$record")
fi
[ "$(id -u)" -eq 0 ] || die "needs root for network namespaces"
for tool in ip unshare mount timeout; do command -v $tool >/dev/null || die "needs '$tool' (iproute2, util-linux, coreutils)"; done
bin=$build/bin
for b in sim_render sim_serve sim_odometry camera_node fusion_node tracker_node monitor supervisor config_check recorder replay; do
  [ -x "$bin/$b" ] || die "$bin/$b is missing: build all targets first (cmake --build $build)"
done
if [ "$discovery" = server ]; then command -v fast-discovery-server >/dev/null || die "needs fast-discovery-server (fastdds-tools)"; fi

# The bed, rendered once (into a temporary name, so an interrupted render is never reused).
frames=$(awk -v l="$length_m" -v v="$speed" 'BEGIN { n = int(l / v * 55 + 0.5); if (n < 20) n = 20; print n }')
[ -n "$dataset" ] || dataset=$top/out/datasets/${preset}_seed${seed}_${speed}mps_${cameras}cam_${resolution}_${frames}f_$("$bin/sim_render" --version)
if [ ! -f "$dataset/truth.pbtxt" ]; then
  echo "Rendering the simulated bed: $preset, $length_m m at $speed m/s, $cameras cameras at $resolution ($frames frames)..."
  rm -rf "$dataset.rendering"
  mkdir -p "$(dirname "$dataset")"
  "$bin/sim_render" --out="$dataset.rendering" --preset="$preset" --seed="$seed" --cameras="$cameras" \
    --resolution="$resolution" --speed="$speed" --frames="$frames" --threads="$(nproc)" >/dev/null
  rm -rf "$dataset"
  mv "$dataset.rendering" "$dataset"
fi
dataset=$(cd "$dataset" && pwd)

rm -rf "$out"
mkdir -p "$out/logs" "$out/state"
out=$(cd "$out" && pwd)

# --- Addresses and namespaces (names carry this script's pid: concurrent runs never collide) ---
tag=asp$$
echo "namespaces: $tag-*"
central_address=10.200.0.1
trigger_address=10.200.0.100  # sim_serve's link to the hosts' network (lockstep only)
host_address() { echo "10.200.0.$((11 + $1))"; }
camera_address() { echo "10.201.0.$((1 + $1))"; }
link_address() { echo "10.201.0.$((101 + $1))"; }
ns_central=$tag-central
ns_switch=$tag-switch
ns_cameras=$tag-cameras
ns_host() { echo "$tag-cam$1"; }
ns_single=$tag-host
ns_replay=$tag-replay
replay_address=10.200.0.50

namespaces=()
pids=()
root_rmem=$(cat /proc/sys/net/core/rmem_max)
root_wmem=$(cat /proc/sys/net/core/wmem_max)
cleanup() {
  local code=$?
  trap - EXIT INT TERM
  # Stop every host (its supervisor stops its processes), then remove the namespaces: their links,
  # bridge and addresses go with them.
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  [ "$loss_permille" -eq 0 ] || ip netns exec "$ns_switch" nft list table bridge loss > "$out/logs/loss.txt" 2>&1 || true
  if [ "$link_mbit" -gt 0 ]; then  # each cable's queue: bytes sent, dropped, its backlog
    for ns in "${namespaces[@]}"; do echo "== $ns"; tc -s -n "$ns" qdisc show 2>&1 | grep -A2 tbf; done > "$out/logs/links.txt" 2>&1 || true
  fi
  for ns in "${namespaces[@]}"; do ip netns del "$ns" 2>/dev/null || true; done
  # On kernels where net.core.[rw]mem_max are not per namespace, raising them inside changed this
  # namespace's values: put them back.
  [ "$(cat /proc/sys/net/core/rmem_max)" = "$root_rmem" ] || echo "$root_rmem" > /proc/sys/net/core/rmem_max
  [ "$(cat /proc/sys/net/core/wmem_max)" = "$root_wmem" ] || echo "$root_wmem" > /proc/sys/net/core/wmem_max
  exit "$code"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

add_ns() {
  ip netns add "$1"
  namespaces+=("$1")
  ip -n "$1" link set lo up
  ip -n "$1" link set lo multicast on
}
# veth NS_A IF_A NS_B IF_B [MTU]: a cable between two namespaces (created inside them: nothing
# appears in this namespace, not even for a moment).
veth() {
  ip link add "$2" mtu "${5:-1500}" netns "$1" type veth peer name "$4" mtu "${5:-1500}" netns "$3"
  ip -n "$1" link set "$2" up
  ip -n "$3" link set "$4" up
}
# cable NS_A IF_A NS_B IF_B: a host's cable to the switch, both directions at --link-mbit when set
# (a burst of 1 ms of the rate, at least two frames; a queue of 50 ms).
cable() {
  veth "$@" "$mtu"
  [ "$link_mbit" -gt 0 ] || return 0
  local burst=$((link_mbit * 125 > 2 * mtu ? link_mbit * 125 : 2 * mtu))
  tc -n "$1" qdisc add dev "$2" root tbf rate "${link_mbit}mbit" burst "$burst" latency 50ms
  tc -n "$3" qdisc add dev "$4" root tbf rate "${link_mbit}mbit" burst "$burst" latency 50ms
}
# The UDP socket limits deploy/sysctl/90-asparagus-dds.conf sets on each onboard computer: the
# profile asks for 4 MB buffers, the kernel caps them at net.core.[rw]mem_max. Recent kernels give
# each namespace a read-only copy of this machine's values; older ones share one writable value
# (then cleanup puts it back).
raise_socket_buffers() {
  local k
  for k in rmem_max wmem_max; do
    [ "$(ip netns exec "$1" cat /proc/sys/net/core/$k)" -ge 4194304 ] && continue
    if ! ip netns exec "$1" sh -c "echo 8388608 > /proc/sys/net/core/$k" 2>/dev/null; then
      echo "run_multihost: warning: net.core.$k is $(ip netns exec "$1" cat /proc/sys/net/core/$k) in the" \
        "namespaces and cannot be raised there; ground tiles will be lost over UDP. Raise it on this" \
        "machine: sysctl -w net.core.$k=8388608" >&2
    fi
  done
}

if [ "$single_host" -eq 1 ]; then
  add_ns "$ns_single"
  ip -n "$ns_single" route add 224.0.0.0/4 dev lo
  for ((i = 0; i < cameras; i++)); do ip -n "$ns_single" addr add "127.0.0.$((2 + i))/32" dev lo; done
  first_camera=127.0.0.2
else
  add_ns "$ns_switch"
  ip -n "$ns_switch" link add br0 mtu "$mtu" type bridge
  ip -n "$ns_switch" link set br0 up
  # A noisy network: the switch drops a share of the frames it forwards, each by chance.
  if [ "$loss_permille" -gt 0 ]; then
    ip netns exec "$ns_switch" nft -f - <<NFT
table bridge loss {
  chain forward {
    type filter hook forward priority 0;
    ether type ip numgen random mod 1000 < $loss_permille counter drop
  }
}
NFT
  fi
  add_ns "$ns_cameras"
  add_ns "$ns_central"
  cable "$ns_central" eth0 "$ns_switch" p-central
  ip -n "$ns_switch" link set p-central master br0
  ip -n "$ns_central" addr add "$central_address/24" dev eth0
  ip -n "$ns_central" route add 224.0.0.0/4 dev eth0
  raise_socket_buffers "$ns_central"
  for ((i = 0; i < cameras; i++)); do
    ns=$(ns_host $i)
    add_ns "$ns"
    cable "$ns" eth0 "$ns_switch" "p-cam$i"
    ip -n "$ns_switch" link set "p-cam$i" master br0
    ip -n "$ns" addr add "$(host_address $i)/24" dev eth0
    ip -n "$ns" route add 224.0.0.0/4 dev eth0
    raise_socket_buffers "$ns"
    # The camera's own cable: the camera answers on its address, and only host cam<i> reaches it.
    veth "$ns" gige0 "$ns_cameras" "gv$i"
    ip -n "$ns" addr add "$(link_address $i)/24" dev gige0
    ip -n "$ns_cameras" addr add "$(camera_address $i)/32" dev "gv$i"
    ip -n "$ns_cameras" route add "$(link_address $i)/32" dev "gv$i"
  done
  first_camera=$(camera_address 0)
  if [ -n "$replay" ]; then
    add_ns "$ns_replay"
    cable "$ns_replay" eth0 "$ns_switch" p-replay
    ip -n "$ns_switch" link set p-replay master br0
    ip -n "$ns_replay" addr add "$replay_address/24" dev eth0
    ip -n "$ns_replay" route add 224.0.0.0/4 dev eth0
    raise_socket_buffers "$ns_replay"
  fi
  if [ "$pace" = lockstep ] && [ -z "$replay" ]; then
    # The trigger generator hears every host's progress over the vehicle's network.
    cable "$ns_cameras" eth0 "$ns_switch" p-trigger
    ip -n "$ns_switch" link set p-trigger master br0
    ip -n "$ns_cameras" addr add "$trigger_address/24" dev eth0
    ip -n "$ns_cameras" route add 224.0.0.0/4 dev eth0
    raise_socket_buffers "$ns_cameras"
  fi
fi

# --- Configuration, one folder per host (what /etc/asparagus holds on that computer) ---
transport=$top/deploy/dds/multi_host_udp.xml
if [ "$single_host" -eq 1 ]; then
  transport=$top/deploy/dds/single_host.xml
elif [ "$discovery" = server ]; then
  # The shipped profile with the server's address set to the central host's.
  transport=$out/discovery_server.xml
  sed "s|<address>[0-9.]*</address>|<address>$central_address</address>|" \
    "$top/deploy/dds/discovery_server.xml" > "$transport"
  grep -q "<address>$central_address</address>" "$transport" || die "could not set the discovery server address in $transport"
fi
profiles="profiles_file: \"$top/deploy/dds/qos.xml\" profiles_file: \"$transport\""
profiles_arg=$top/deploy/dds/qos.xml,$transport

rig=$out/rig.pbtxt
"$bin/sim_serve" --print-rig --pace "$pace" "$dataset" --first-address "$first_camera" > "$rig"
ids=($(sed -n 's/^  id: "\(.*\)"$/\1/p' "$rig"))
[ "${#ids[@]}" -eq "$cameras" ] || die "$dataset has ${#ids[@]} cameras, --cameras says $cameras"
if [ "$single_host" -eq 0 ]; then
  # The simulated cameras answer GigE Vision discovery only on the loopback; across a cable the
  # camera node opens its camera by address.
  sed -i '/^ *serial: /d' "$rig"
fi
if [ -n "$replay_frames" ]; then
  # Each camera's source: its frame recording instead of its GigE Vision camera.
  awk -v dir="$replay_frames" 'skip { if ($0 ~ /^  }/) skip = 0; next }
    /^  id: "/ { id = $2; gsub(/"/, "", id) }
    /^  aravis \{/ { print "  recording { path: \"" dir "/" id ".mcap\" realtime: false }"; skip = $0 !~ /}$/; next }
    { print }' \
    "$rig" > "$rig.frames" && mv "$rig.frames" "$rig"
  for id in "${ids[@]}"; do [ -f "$replay_frames/$id.mcap" ] || die "--replay-frames: no $replay_frames/$id.mcap"; done
fi
"$bin/config_check" rig "$rig" >/dev/null

node_config() {  # node_config NODE HOST_DIR [camera id]: writes HOST_DIR/NODE[-id].pbtxt
  local dst=$2/$1${3:+-$3}.pbtxt
  cp "$rig" "$2/rig.pbtxt"
  sed -e "s|^rig_file: .*|rig_file: \"rig.pbtxt\"|" -e "s|^dds {.*|dds { domain_id: $domain $profiles }|" \
    -e "s|^diagnostics_rate_hz: .*|diagnostics_rate_hz: 2|" "$top/deploy/config/$1.pbtxt" > "$dst"
  [ "$pace" = realtime ] || echo "pacing: LOCKSTEP" >> "$dst"
  case "$1" in
    tracker_node)
      echo "odometry_node: \"sim_odometry\"" >> "$dst"
      # A restarted node goes on from its state, as in run_system.sh (deploy/README.md, "Crash survival").
      echo "checkpoint_file: \"$out/state/tracker.checkpoint\"" >> "$dst" ;;
    fusion_node)
      printf 'state_file: "%s"\nstate_max_age_s: 3600\n' "$out/state/fusion.state" >> "$dst" ;;
    camera_node)
      sed -i -e "s|^camera_id: .*|camera_id: \"$3\"|" \
        -e "s|^classifier_file: .*|classifier_file: \"$top/camera_node/models/learned_field.pbtxt\"|" \
        -e "s|^features_rate_hz: .*|features_rate_hz: 0|" "$dst"
      [ -z "$record_frames" ] || echo "record_frames { path: \"$record_frames/$3.mcap\" }" >> "$dst" ;;
  esac
  "$bin/config_check" "$1" "$dst" >/dev/null || die "$dst: rejected by config_check"
}
proc() {  # proc NAME RESTART LOG ARGV... : one supervised process
  local name=$1 restart=$2 log=$3 argv="" a
  shift 3
  for a in "$@"; do argv+="${argv:+, }\"$a\""; done
  echo "process { name: \"$name\" argv: [$argv] restart: $restart${log:+ log_file: \"$log\"} }"
}
supervisor_tail() {  # the run ends with the monitor on the central host; others run until stopped
  [ -n "${1:-}" ] && echo "done_when_exits: \"$1\""
  echo "restart_backoff_s: 0.5"
  echo "max_backoff_s: 5"
  echo "stop_timeout_s: 10"
}

stamps=$out/stamps.txt
hosts_dir=$out/hosts
mkdir -p "$hosts_dir"
central_processes() {  # the central computer's processes, into the supervisor config on stdout
  local dir=$1
  if [ "$discovery" = server ] && [ "$single_host" -eq 0 ]; then
    proc fast-discovery-server true "$out/logs/fast-discovery-server.log" \
      "$(command -v fast-discovery-server)" -i 0 -l "$central_address" -p 11811
  fi
  proc sim_odometry true "$out/logs/sim_odometry.log" "$bin/sim_odometry" --dataset "$dataset" --stamps "$stamps" \
    --domain "$domain" --profiles "$profiles_arg" --pace "$pace"
  fusion_and_tracker "$dir"
}
fusion_and_tracker() {  # fusion_and_tracker HOST_DIR
  proc fusion_node true "$out/logs/fusion_node.log" "$bin/fusion_node" "$1/fusion_node.pbtxt"
  proc tracker_node true "$out/logs/tracker_node.log" "$bin/tracker_node" "$1/tracker_node.pbtxt"
}
# recorder_process FILE TOPICS READY_WHEN RESTART: records TOPICS ("" for every topic) to FILE,
# reporting its progress once it records READY_WHEN (recorder --ready-when); RESTART true: the
# supervisor restarts it (it goes on in FILE_001.mcap ...), on any exit, a full disk's too.
recorder_process() {
  proc recorder "$4" "$out/logs/recorder.log" "$bin/recorder" --out "$1" --profiles "$profiles_arg" \
    --domain "$domain" ${2:+--topics "$2"} --ready-when "$3"
}
monitor_process() {
  proc monitor false "" "$bin/monitor" --dataset "$dataset" --stamps "$stamps" --domain "$domain" \
    --profiles "$profiles_arg" --out "$out" --timeout-s "$timeout_s" --pace "$pace"
}
camera_process() {  # camera_process HOST_DIR INDEX: restarted, but not once a replayed recording ended
  local restart=true
  [ -z "$replay_frames" ] || restart=false
  proc "camera_node/${ids[$2]}" "$restart" "$out/logs/camera_node-${ids[$2]}.log" "$bin/camera_node" \
    "$1/camera_node-${ids[$2]}.pbtxt"
}
serve_process() {
  if [ "$pace" = lockstep ]; then
    proc sim_serve true "$out/logs/sim_serve.log" "$bin/sim_serve" "$dataset" --first-address "$first_camera" \
      --pace lockstep --domain "$domain" --profiles "$profiles_arg" --lockstep-odometry sim_odometry \
      --lockstep-wait "monitor${record:+,recorder}"
  else
    proc sim_serve true "$out/logs/sim_serve.log" "$bin/sim_serve" "$dataset" --first-address "$first_camera" \
      --wall-clock-stamps "$stamps" --loop --start-together ${rate_hz:+--rate-hz "$rate_hz"}
  fi
}

# start_host NS NAME SUPERVISOR_CONFIG: the host's supervisor in the host's namespace, with a
# private /dev/shm and its own hostname, bounded by the run's timeout; output to
# logs/supervisor-NAME.log.
start_host() {
  : > "$out/logs/supervisor-$2.log"
  timeout -s TERM -k 15 "$((timeout_s + 30))" ip netns exec "$1" \
    unshare --mount --uts --propagation private sh -c \
    'mount -t tmpfs -o size=512m,mode=1777 asparagus-shm /dev/shm && echo "$0" > /proc/sys/kernel/hostname && exec "$1" "$2"' \
    "$2" "$bin/supervisor" "$3" >"$out/logs/supervisor-$2.log" 2>&1 &
  pids+=($!)
}
# wait_for FILE TEXT WHAT: until FILE contains TEXT, at most 60 s.
wait_for() {
  local deadline=$((SECONDS + 60))
  until grep -qF "$2" "$1" 2>/dev/null; do
    [ "$SECONDS" -lt "$deadline" ] || die "$3 did not start within 60 s (see $1)"
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null || die "$3: a host stopped early (see $out/logs)"; done
    sleep 0.05
  done
}

# --replay: fusion_node and tracker_node on the central host, a recorder of their outputs beside them,
# and the replay on host "replay" (on one host with --single-host: their DDS is shared memory). The
# run ends when the replay has seen both finish the recording's last instant; the recorder's file
# is ended when its host stops.
run_replay() {
  local central_ns=$ns_central central_dir=$hosts_dir/central outputs=$out/outputs.mcap code i
  [ "$single_host" -eq 0 ] || { central_ns=$ns_single; central_dir=$hosts_dir/host; }
  mkdir -p "$central_dir" "$hosts_dir/replay"
  node_config fusion_node "$central_dir"
  node_config tracker_node "$central_dir"
  local nodes=fusion_node,tracker_node fed="fusion_node and tracker_node"
  local outputs_topics=rt/asparagus/hypotheses,rt/asparagus/tracks,rt/asparagus/harvest_targets ready
  ready=$outputs_topics
  if [ -n "$replay_frames" ]; then
    for ((i = 0; i < cameras; i++)); do nodes+=",camera_node/${ids[$i]}"; done
    fed="$cameras camera nodes (frames of $replay_frames), fusion_node and tracker_node"
    outputs_topics=rt/asparagus/ground_tiles,$outputs_topics
    ready=rt/asparagus/ground_tiles=$cameras,$ready
  fi
  local feed
  feed=$(proc replay false "" "$bin/replay" "$replay" --profiles "$profiles_arg" --domain "$domain" --pace lockstep \
    --lockstep-nodes "$nodes" --lockstep-wait recorder --topics "$replay_topics" \
    --stall-timeout-s "$timeout_s")
  {
    recorder_process "$outputs" "$outputs_topics" "$ready" false  # the replay's instrument
    fusion_and_tracker "$central_dir"
    [ -z "$replay_frames" ] || [ "$single_host" -eq 0 ] || for ((i = 0; i < cameras; i++)); do
      node_config camera_node "$central_dir" "${ids[$i]}"
      camera_process "$central_dir" $i
    done
    if [ "$single_host" -eq 1 ]; then echo "$feed"; supervisor_tail replay; else supervisor_tail; fi
  } > "$central_dir/supervisor.pbtxt"
  echo "Replay of $replay ($replay_topics) into $fed (logs in $out/logs)"
  local stop_pids=()
  if [ "$single_host" -eq 1 ]; then
    start_host "$ns_single" host "$central_dir/supervisor.pbtxt"
    done_pid=${pids[-1]} done_name=host
  else
    { echo "$feed"; supervisor_tail replay; } > "$hosts_dir/replay/supervisor.pbtxt"
    start_host "$ns_central" central "$central_dir/supervisor.pbtxt"
    stop_pids+=("${pids[-1]}")
    for ((i = 0; i < cameras && ${#replay_frames} > 0; i++)); do
      mkdir -p "$hosts_dir/cam$i"
      node_config camera_node "$hosts_dir/cam$i" "${ids[$i]}"
      { camera_process "$hosts_dir/cam$i" $i; supervisor_tail; } > "$hosts_dir/cam$i/supervisor.pbtxt"
      start_host "$(ns_host $i)" "cam$i" "$hosts_dir/cam$i/supervisor.pbtxt"
      stop_pids+=("${pids[-1]}")
    done
    start_host "$ns_replay" replay "$hosts_dir/replay/supervisor.pbtxt"
    done_pid=${pids[-1]} done_name=replay
  fi
  tail -n +1 -f --pid="$done_pid" "$out/logs/supervisor-$done_name.log" &
  local tail_pid=$!
  set +e
  wait "$done_pid"
  code=$?
  wait "$tail_pid"
  for pid in "${stop_pids[@]}"; do kill -TERM "$pid" 2>/dev/null; done
  for pid in "${stop_pids[@]}"; do wait "$pid"; done
  set -e
  if [ "$code" -ne 0 ] || [ ! -s "$outputs" ]; then
    echo "run_multihost: the replay failed (exit code $code); logs in $out/logs" >&2
    exit 1
  fi
  echo "outputs: $outputs"
}
# The hosts start in the order a real run needs, each once the one before is ready: the cameras
# (sim_serve loads the whole bed first), the central computer (the monitor listening), then the
# camera computers together. The first frame a camera sends is trigger 0 of the bed, so camera
# nodes that started before their camera was served would join late, one back-off apart.
if [ -n "$replay" ]; then
  run_replay
  exit 0
fi
mkdir -p "$hosts_dir/cameras"
{ serve_process; supervisor_tail; } > "$hosts_dir/cameras/supervisor.pbtxt"
if [ "$single_host" -eq 1 ]; then
  central_ns=$ns_single central_name=host central_dir=$hosts_dir/host
else
  central_ns=$ns_central central_name=central central_dir=$hosts_dir/central
fi
mkdir -p "$central_dir"
node_config fusion_node "$central_dir"
node_config tracker_node "$central_dir"
{
  # Before trigger 0 (lockstep), the recorder records every camera's tiles and what fusion and the
  # tracker consume and publish.
  [ -z "$record" ] || recorder_process "$record" "" "rt/asparagus/ground_tiles=$cameras,rt/asparagus/odometry,$(
    )rt/asparagus/hypotheses,rt/asparagus/tracks,rt/asparagus/harvest_targets,rt/asparagus/progress=$((cameras + 3))$(
    [ "$pace" = realtime ] || echo ,rt/asparagus/triggers)" true
  # Lockstep on one host: the trigger source shares the nodes' /dev/shm (their DDS is shared memory).
  [ "$single_host" -eq 0 ] || [ "$pace" = realtime ] || serve_process
  central_processes "$central_dir"
  [ "$single_host" -eq 0 ] || for ((i = 0; i < cameras; i++)); do
    node_config camera_node "$central_dir" "${ids[$i]}"
    camera_process "$central_dir" $i
  done
  monitor_process
  supervisor_tail monitor
} > "$central_dir/supervisor.pbtxt"
for ((i = 0; i < cameras && single_host == 0; i++)); do
  mkdir -p "$hosts_dir/cam$i"
  node_config camera_node "$hosts_dir/cam$i" "${ids[$i]}"
  { camera_process "$hosts_dir/cam$i" $i; supervisor_tail; } > "$hosts_dir/cam$i/supervisor.pbtxt"
done

if [ "$single_host" -eq 1 ]; then
  echo "Single host: $cameras cameras, shared memory (logs in $out/logs)"
  # The cameras in the same network namespace; the nodes share one /dev/shm.
  if [ "$pace" = realtime ]; then
    start_host "$ns_single" cameras "$hosts_dir/cameras/supervisor.pbtxt"
    wait_for "$out/logs/sim_serve.log" "serving $cameras camera(s)" sim_serve
  fi
  start_host "$ns_single" host "$central_dir/supervisor.pbtxt"
  done_pid=${pids[-1]}
else
  echo "Multi-host ($discovery discovery): central $central_address, camera hosts" \
    "$(for ((i = 0; i < cameras; i++)); do printf '%s ' "$(host_address $i)"; done)(logs in $out/logs)"
  start_host "$ns_cameras" cameras "$hosts_dir/cameras/supervisor.pbtxt"
  wait_for "$out/logs/sim_serve.log" "serving $cameras camera(s)" sim_serve
  start_host "$ns_central" central "$central_dir/supervisor.pbtxt"
  done_pid=${pids[-1]}
  wait_for "$out/logs/supervisor-central.log" "waiting for the cameras" "the central host"
  for ((i = 0; i < cameras; i++)); do
    start_host "$(ns_host $i)" "cam$i" "$hosts_dir/cam$i/supervisor.pbtxt"
  done
fi
# The central host's output (the monitor's progress and summary) as it comes.
tail -n +1 -f --pid="$done_pid" "$out/logs/supervisor-$central_name.log" &
tail_pid=$!

# The run ends when the central host's supervisor does (after the monitor's summary).
set +e
wait "$done_pid"
code=$?
wait "$tail_pid"
set -e
# The other hosts' restarts (the central host's are in its summary above), as they were logged.
restarts=$(for log in "$out"/logs/supervisor-*.log; do
  host=$(basename "$log" .log); host=${host#supervisor-}
  [ "$host" = "$central_name" ] || grep -h "restarting (restart" "$log" | sed "s|^info supervisor: |  host $host: |"
done)
[ -z "$restarts" ] || printf 'Restarts on the other hosts:\n%s\n' "$restarts"
if [ "$code" -ne 0 ] || [ ! -f "$out/evaluation.json" ]; then
  echo "run_multihost: the run failed (exit code $code); logs in $out/logs" >&2
  exit 1
fi
echo "evaluation: $out/evaluation.json"
