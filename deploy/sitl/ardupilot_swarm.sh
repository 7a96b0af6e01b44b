#!/usr/bin/env bash
# ArduCopter SITL instances for a swarm flown by hand (a scenario with vehicles.backend = "mavlink").
#
#   ardupilot_swarm.sh start N    start N instances (ARDUCOPTER = the arducopter binary, with copter.parm beside it)
#   ardupilot_swarm.sh stop       stop them
#   ardupilot_swarm.sh status     list them
#
# Instance i (0-based) has system id i+1, MAVLink on tcp:127.0.0.1:$((5760 + 10 * i)) and its home 30 m south
# and 15 - 10 i m east of the swarm frame's origin (ArduPilot's CMAC field, -35.363261, 149.165230, 584 m):
# the x0 of deploy/scenarios/copter_4.toml, so deploy/scenarios/sitl/copter_4_mavlink.toml flies them.
# Working directories (eeprom, logs) and PIDs live in ${SITL_SWARM_DIR:-/tmp/ardupilot-swarm}.
set -euo pipefail
DIR=${SITL_SWARM_DIR:-/tmp/ardupilot-swarm}
LAT0=-35.363261 LON0=149.165230 ALT0=584

start() {
    local n=$1 bin=${ARDUCOPTER:?set ARDUCOPTER to the arducopter SITL binary}
    local parm; parm="$(dirname "$bin")/copter.parm"
    [ -f "$parm" ] || { echo "no copter.parm beside $bin" >&2; exit 2; }
    mkdir -p "$DIR"
    printf 'AHRS_EKF_TYPE 10\nARMING_CHECK 0\n' > "$DIR/swarm.parm"
    for ((i = 0; i < n; i++)); do
        local home; home=$(awk -v i="$i" -v lat0="$LAT0" -v lon0="$LON0" -v alt0="$ALT0" 'BEGIN {
            north = -30; east = 15 - 10 * i; r = 6378137; pi = atan2(0, -1)
            printf "%.8f,%.8f,%s,0", lat0 + north / r * 180 / pi, lon0 + east / (r * cos(lat0 * pi / 180)) * 180 / pi, alt0 }')
        mkdir -p "$DIR/vehicle_$((i + 1))"
        bash -c "cd '$DIR/vehicle_$((i + 1))' && exec '$bin' --model + --speedup 1 --defaults '$parm','$DIR/swarm.parm' \
            -I$i --sysid $((i + 1)) --home $home" > "$DIR/vehicle_$((i + 1))/out.log" 2>&1 < /dev/null &
        echo $! > "$DIR/vehicle_$((i + 1))/pid"
        echo "vehicle $((i + 1)): tcp:127.0.0.1:$((5760 + 10 * i)), home $home, pid $!"
    done
}

stop() {
    for pidfile in "$DIR"/vehicle_*/pid; do
        [ -f "$pidfile" ] || continue
        kill "$(cat "$pidfile")" 2>/dev/null || true
        rm -f "$pidfile"
    done
}

status() {
    for pidfile in "$DIR"/vehicle_*/pid; do
        [ -f "$pidfile" ] || continue
        local pid; pid=$(cat "$pidfile")
        if kill -0 "$pid" 2>/dev/null; then echo "$(basename "$(dirname "$pidfile")"): running (pid $pid)"
        else echo "$(basename "$(dirname "$pidfile")"): gone"; fi
    done
}

case "${1:-}" in
    start) start "${2:?usage: $0 start N}" ;;
    stop) stop ;;
    status) status ;;
    *) echo "usage: $0 start N | stop | status" >&2; exit 2 ;;
esac
