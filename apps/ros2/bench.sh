#!/usr/bin/env bash
# Runs `synhand bench-bridges --ros2 ...` inside a network namespace of its own (as root), so
# that DDS discovery never leaves the machine: loopback and a veth pair inside, nothing else.
#   sudo apps/ros2/bench.sh [synhand binary] CONFIG [bench-bridges flags...]
set -euo pipefail
bin=${SYNHAND_BIN:-target/release/synhand}
bin=$(readlink -f "$bin")
exec unshare -n bash -c '
set -e
ip link set lo up
ip link add synhand0 type veth peer name synhand1
ip addr add 10.213.0.1/24 dev synhand0
ip link set synhand0 up multicast on
ip link set synhand1 up
ip route add 224.0.0.0/4 dev synhand0
exec "$0" bench-bridges --ros2 "$@"
' "$bin" "$@"
