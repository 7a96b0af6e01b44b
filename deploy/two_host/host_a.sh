#!/usr/bin/env bash
# Host A: Zenoh router, bundled plant (MAVLink on loopback) and gateway, lockstep clock.
# usage: host_a.sh SCENARIO A_ADDRESS [PORTS]
# SECURE_DIR=DIR (made by `swarm secure SCENARIO --router tcp/A:7447 --out DIR`): a secured swarm -
# the router authenticates every process and enforces access control; every process is its client.
set -euo pipefail
scenario=$1 a=$2 ports=${3:-14551,14552,14553,14554}
swarm=${SWARM:-two_host}
if [[ -n ${SECURE_DIR:-} ]]; then
    swarm router --listen "tcp/$a:7447" --config "$SECURE_DIR/router.json5" --alarms "$swarm" &
    session=(--config "$SECURE_DIR/gateway.json5")
else
    swarm router --listen "tcp/$a:7447" &
    session=(--listen "tcp/$a:0")
fi
sleep 1
swarm plant --scenario "$scenario" --ports "$ports" --clock lockstep --out "${OUT:-runs/two_host}" &
swarm gateway --scenario "$scenario" --swarm "$swarm" --clock lockstep --ports "$ports" \
    --connect "tcp/$a:7447" "${session[@]}" &
wait
