"""The gateway in wall-clock mode forwards each vehicle's newest report, never a backlog in turn, and
commands zero velocity to a vehicle whose command is older than the age limit."""

import contextlib
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest
import zenoh

from gateway.bridge import Gateway, newest_reports
from swarm.mavlink_udp import POSITION_ONLY_MASK, VELOCITY_ONLY_MASK, MavlinkUdp, three
from swarm.scenario import load_scenario
from swarm.wire import CommandMsg, TelemetryMsg, command_key, decode_telemetry, encode_command, telemetry_key

from conftest import SCENARIOS, lone_session

RING_50HZ = SCENARIOS / "rates" / "ring_50hz.toml"
BACKLOG = 20


@pytest.mark.timeout(10)
def test_newest_report_of_each_vehicle_wins_in_the_order_vehicles_first_came():
    def report(ms: int) -> SimpleNamespace:
        return SimpleNamespace(time_boot_ms=ms)

    batch = [(2, report(20)), (1, report(20)), (2, report(40)), (2, report(0)), (1, report(60))]
    kept, superseded = newest_reports(batch)
    assert [(vid, msg.time_boot_ms) for vid, msg in kept] == [(2, 40), (1, 60)]  # a late old datagram loses too
    assert superseded == 3
    assert newest_reports([]) == ([], 0)


def _telemetry_out(clock: str, reporting: int, nan_tick: int | None = None) -> tuple[list[TelemetryMsg], dict]:
    """Queue ``BACKLOG`` reports from each of the first ``reporting`` vehicles of ring_50hz (vehicle
    i at (3 i, 0.1 k) m at tick k, at NaN in tick ``nan_tick``) in a real gateway's sockets, then let
    it run: vehicle 1's telemetry it publishes, and its counters and rejects."""
    scenario = load_scenario(RING_50HZ)
    ids = [a.id for a in scenario.agents]
    with contextlib.ExitStack() as stack:
        vehicles = {}
        for i in ids:
            vehicles[i] = MavlinkUdp(i, 1, bind=("127.0.0.1", 0))
            stack.callback(vehicles[i].close)
        session = stack.enter_context(lone_session())
        sub = session.declare_subscriber(telemetry_key("gw", ids[0]), zenoh.handlers.FifoChannel(256))
        stack.callback(sub.undeclare)
        gw = Gateway(session, "gw", RING_50HZ, [], [vehicles[i].port for i in ids], clock, 0.5)
        stack.callback(gw.close)
        for i in ids[:reporting]:  # reports queue in the gateway's sockets before it reads
            vehicles[i].peer = ("127.0.0.1", gw.links[i].port)
            for k in range(BACKLOG):
                y = float("nan") if k == nan_tick else 0.1 * k
                vehicles[i].send(vehicles[i].mav.local_position_ned_encode(k * 20, *three([3.0 * i, y]), *three([0.0, 0.0])))
        time.sleep(0.1)
        runner = threading.Thread(target=gw.run, daemon=True)
        runner.start()
        stack.callback(runner.join, 10.0)
        stack.callback(gw.stop.set)
        out: list[TelemetryMsg] = []
        deadline, quiet_since = time.monotonic() + 10.0, time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - quiet_since < 0.5:  # until 0.5 s without news
            while (sample := sub.handler.try_recv()) is not None:
                out.append(decode_telemetry(bytes(sample.payload), ids[0], scenario.n, set(ids)))
                quiet_since = time.monotonic()
            time.sleep(0.02)
        counts = {**gw.counts, **{f"rejected {reason}": n for reason, n in gw.rejected.items()}}
    assert not runner.is_alive()
    return out, counts


@pytest.mark.timeout(60)
def test_a_backlog_of_reports_goes_out_as_the_newest_only():
    out, counts = _telemetry_out("wallclock", reporting=1)
    assert [tel.k for tel in out] == [BACKLOG - 1]
    assert counts["telemetry_superseded"] == BACKLOG - 1 and counts["telemetry"] == 1


@pytest.mark.timeout(60)
def test_a_report_at_nan_is_dropped_and_does_not_supersede_a_good_one():
    out, counts = _telemetry_out("wallclock", reporting=1, nan_tick=BACKLOG - 1)
    assert [tel.k for tel in out] == [BACKLOG - 2]
    assert counts["rejected not_finite"] == 1 and counts["telemetry_superseded"] == BACKLOG - 2


@pytest.mark.timeout(60)
def test_in_lockstep_every_report_goes_out():
    out, counts = _telemetry_out("lockstep", reporting=4)  # a tick goes out once every vehicle reported it
    assert [tel.k for tel in out] == list(range(BACKLOG))
    for tel in out:  # in reach: within twice the 4 m sensing radius of vehicle 1 at x = 3 m
        assert list(tel.others.ids) == [2, 3]  # vehicle 4, 9 m away, is not
        assert list(tel.others.x[:, 0]) == [6.0, 9.0] and list(tel.others.x[:, 1]) == pytest.approx([0.1 * tel.k] * 2)
    assert "telemetry_superseded" not in counts and counts["telemetry"] == 4 * BACKLOG


def _setpoints_of(vehicle: MavlinkUdp, seconds: float) -> list[tuple[int, str, tuple[float, float]]]:
    """(time_boot_ms, "velocity", (vx, vy)) of every velocity setpoint and (time_boot_ms, "hold", (x, y)) of
    every position-only one the vehicle receives within ``seconds``."""
    out, deadline = [], time.monotonic() + seconds
    while time.monotonic() < deadline:
        for msg in vehicle.receive():
            if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and msg.type_mask == VELOCITY_ONLY_MASK:
                out.append((int(msg.time_boot_ms), "velocity", (msg.vx, msg.vy)))
            elif msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and msg.type_mask == POSITION_ONLY_MASK:
                out.append((int(msg.time_boot_ms), "hold", (msg.x, msg.y)))
        time.sleep(0.01)
    return out


def _running_gateway(stack: contextlib.ExitStack, age_limit: float) -> tuple[Gateway, zenoh.Session, dict[int, MavlinkUdp]]:
    """A wall-clock gateway of the ring at 50 Hz running on its thread, with one vehicle socket per
    vehicle and its Zenoh session; all stopped and closed with ``stack``."""
    ids = [a.id for a in load_scenario(RING_50HZ).agents]
    vehicles = {i: stack.enter_context(contextlib.closing(MavlinkUdp(i, 1, bind=("127.0.0.1", 0)))) for i in ids}
    session = stack.enter_context(lone_session())
    gw = Gateway(session, "gw", RING_50HZ, [], [vehicles[i].port for i in ids], "wallclock", age_limit)
    stack.callback(gw.close)
    runner = threading.Thread(target=gw.run, daemon=True)
    runner.start()
    stack.callback(runner.join, 10.0)
    stack.callback(gw.stop.set)
    return gw, session, vehicles


@pytest.mark.timeout(60)
def test_a_vehicle_whose_command_is_older_than_the_age_limit_is_held_where_it_reported():
    with contextlib.ExitStack() as stack:
        gw, session, vehicles = _running_gateway(stack, 0.2)
        first = vehicles[1]
        assert _setpoints_of(first, 1.0) == []  # no report yet: nowhere to hold it (the plant holds it itself)
        first.peer = ("127.0.0.1", gw.links[1].port)
        first.send(first.mav.local_position_ned_encode(3 * 20, *three([3.0, 0.0]), *three([0.0, 0.0])))
        time.sleep(0.3)  # the gateway has the report of tick 3: a command of tick 3 goes to the vehicle
        session.put(command_key("gw", 1), encode_command(CommandMsg(1, 3, 0.06, np.array([1.0, 0.5]))))
        assert _setpoints_of(first, 1.0) == [
            (60, "hold", (3.0, 0.0)),  # reported, but no command within the age limit: held there
            (60, "velocity", (1.0, 0.5)),  # the command
            (60, "hold", (3.0, 0.0))]  # 0.2 s after it
        assert gw.counts["held_stale_command"] == 2 and gw.counts["commands"] == 1


@pytest.mark.timeout(60)
def test_a_command_that_lags_its_vehicle_by_more_than_the_age_limit_is_late_and_not_flown():
    with contextlib.ExitStack() as stack:
        gw, session, vehicles = _running_gateway(stack, 0.06)  # 3 ticks at 50 Hz
        first = vehicles[1]
        first.peer = ("127.0.0.1", gw.links[1].port)
        first.send(first.mav.local_position_ned_encode(10 * 20, *three([3.0, 0.0]), *three([0.0, 0.0])))
        time.sleep(0.3)  # the gateway has the report of tick 10
        for k in (6, 7):  # 4 ticks behind it: computed from telemetry 80 ms old; 3 behind: within the limit
            session.put(command_key("gw", 1), encode_command(CommandMsg(1, k, k * 0.02, np.array([1.0, 0.5]))))
        flown = [s for s in _setpoints_of(first, 0.5) if s[1] == "velocity"]
        assert flown == [(140, "velocity", (1.0, 0.5))] and gw.rejected["late"] == 1
