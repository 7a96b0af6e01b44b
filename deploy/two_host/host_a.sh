#!/usr/bin/env bash
# Host A: Zenoh router, bundled plant (MAVLink on loopback), gateway and the recorder, lockstep clock;
# once the flight is over, OUT (default runs/two_host) holds the run: plant.json, recording.mcap,
# metrics.json and the plots (swarm report OUT makes them again).
# usage: host_a.sh SCENARIO A_ADDRESS [PORTS]      (paths relative to where it is started)
# SECURE_DIR=DIR (made by `swarm secure SCENARIO --router tcp/A:7447 --out DIR`): a secured swarm -
# the router authenticates every process and enforces access control; every process is its client.
set -euo pipefail
scenario=$1 a=$2 ports=${3:-14551,14552,14553,14554}
swarm=${SWARM:-two_host} out=${OUT:-runs/two_host}
if [[ -n ${SECURE_DIR:-} ]]; then
    swarm router --listen "tcp/$a:7447" --config "$SECURE_DIR/router.json5" --alarms "$swarm" &
    session=(--config "$SECURE_DIR/gateway.json5") observer=(--config "$SECURE_DIR/monitor.json5")
else
    swarm router --listen "tcp/$a:7447" &
    session=(--listen "tcp/$a:0") observer=(--listen "tcp/$a:0")
fi
sleep 1
swarm record --scenario "$scenario" --swarm "$swarm" --connect "tcp/$a:7447" "${observer[@]}" --out "$out" &
recorder=$!
sleep 1   # subscribed before the flight starts (it prints "recording swarm ...")
swarm plant --scenario "$scenario" --ports "$ports" --clock lockstep --out "$out" &
plant=$!
swarm gateway --scenario "$scenario" --swarm "$swarm" --clock lockstep --ports "$ports" \
    --connect "tcp/$a:7447" "${session[@]}" &
wait "$plant" "$recorder" || true
swarm report "$out" > /dev/null   # again, now with the plant's truth
jobs -p | xargs -r kill 2>/dev/null || true   # the router and the gateway
wait
