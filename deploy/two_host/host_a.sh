#!/usr/bin/env bash
# Host A: Zenoh router, bundled plant (MAVLink on loopback) and gateway, lockstep clock.
# usage: host_a.sh SCENARIO A_ADDRESS [PORTS]
set -euo pipefail
scenario=$1 a=$2 ports=${3:-14551,14552,14553,14554}
swarm=${SWARM:-two_host}
swarm router --listen "tcp/$a:7447" &
sleep 1
swarm plant --scenario "$scenario" --ports "$ports" --clock lockstep --out "${OUT:-runs/two_host}" &
swarm gateway --scenario "$scenario" --swarm "$swarm" --clock lockstep --ports "$ports" \
    --connect "tcp/$a:7447" --listen "tcp/$a:0" &
wait
