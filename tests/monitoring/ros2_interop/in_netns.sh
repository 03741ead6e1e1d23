#!/usr/bin/env bash
# Runs a command in a fresh network namespace whose loopback carries multicast (Cyclone DDS needs
# the route) and with a private /dev/shm: DDS discovery on lo only, no other run's traffic. Needs
# root; without it exits 77 (CTest counts the test as skipped).
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then
  echo "in_netns: needs root for a private network namespace: skipped" >&2
  exit 77
fi
exec unshare --net --mount --propagation private bash -c \
  'mount -t tmpfs -o size=64m tmpfs /dev/shm && ip link set lo up && ip link set lo multicast on &&
   ip route add 224.0.0.0/4 dev lo && exec "$@"' in_netns "$@"
