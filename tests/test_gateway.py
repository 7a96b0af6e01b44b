"""The gateway in wall-clock mode forwards each vehicle's newest report, never a backlog in turn."""

import threading
import time
from types import SimpleNamespace

import pytest
import zenoh

from gateway.bridge import Gateway, newest_reports
from swarm.mavlink_udp import MavlinkUdp, three
from swarm.scenario import load_scenario
from swarm.wire import decode_telemetry, telemetry_key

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


@pytest.mark.timeout(60)
def test_a_backlog_of_reports_goes_out_as_the_newest_only():
    scenario = load_scenario(RING_50HZ)
    ids = [a.id for a in scenario.agents]
    vehicles = {i: MavlinkUdp(i, 1, bind=("127.0.0.1", 0)) for i in ids}
    with lone_session() as session:
        sub = session.declare_subscriber(telemetry_key("gw", ids[0]), zenoh.handlers.FifoChannel(64))
        gw = Gateway(session, "gw", RING_50HZ, [], [vehicles[i].port for i in ids], "wallclock", 0.5)
        runner = threading.Thread(target=gw.run)
        try:
            vehicle = vehicles[ids[0]]
            vehicle.peer = ("127.0.0.1", gw.links[ids[0]].port)
            for k in range(BACKLOG):  # reports queue in the gateway's socket before it reads
                vehicle.send(vehicle.mav.local_position_ned_encode(k * 20, *three([0.1 * k, 0.0]), *three([0.0, 0.0])))
            time.sleep(0.1)
            runner.start()
            deadline = time.monotonic() + 10.0
            ticks: list[int] = []
            while time.monotonic() < deadline and not ticks:
                while (sample := sub.handler.try_recv()) is not None:
                    ticks.append(decode_telemetry(bytes(sample.payload), ids[0], scenario.n, set(ids)).k)
                time.sleep(0.02)
            time.sleep(0.3)  # nothing else may follow
            while (sample := sub.handler.try_recv()) is not None:
                ticks.append(decode_telemetry(bytes(sample.payload), ids[0], scenario.n, set(ids)).k)
        finally:
            gw.stop.set()
            if runner.is_alive():
                runner.join(10.0)
            gw.close()
            sub.undeclare()
            for v in vehicles.values():
                v.close()
    assert ticks == [BACKLOG - 1]
    assert gw.counts["telemetry_superseded"] == BACKLOG - 1 and gw.counts["telemetry"] == 1
