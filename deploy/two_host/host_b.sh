#!/usr/bin/env bash
# Host B: one agent process per agent of the scenario, connected to host A's router.
# usage: host_b.sh SCENARIO A_ADDRESS B_ADDRESS [IDS]
set -euo pipefail
scenario=$1 a=$2 b=$3 ids=${4:-1 2 3 4}
swarm=${SWARM:-two_host}
for i in $ids; do
    swarm agent --scenario "$scenario" --swarm "$swarm" --clock lockstep --id "$i" \
        --connect "tcp/$a:7447" --listen "tcp/$b:0" &
done
wait
