#!/usr/bin/env bash
# Host B: one agent process per agent of the scenario, connected to host A's router.
# usage: host_b.sh SCENARIO A_ADDRESS B_ADDRESS [IDS]
# SECURE_DIR=DIR: a secured swarm (see host_a.sh); each agent takes its own credentials from it.
set -euo pipefail
scenario=$1 a=$2 b=$3 ids=${4:-1 2 3 4}
swarm=${SWARM:-two_host}
for i in $ids; do
    if [[ -n ${SECURE_DIR:-} ]]; then session=(--config "$SECURE_DIR/agent-$i.json5"); else session=(--listen "tcp/$b:0"); fi
    swarm agent --scenario "$scenario" --swarm "$swarm" --clock lockstep --id "$i" \
        --connect "tcp/$a:7447" "${session[@]}" &
done
wait
