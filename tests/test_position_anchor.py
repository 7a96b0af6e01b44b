"""Velocity setpoints anchored in position (PX4): the target is the integral of the commanded
velocities, leashed to the vehicle; the emulated firmware flies the velocity plus its position gain
times the distance to the target; the vehicle's setpoints on a real UDP link carry it."""

import socket
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gateway.autopilots import autopilot_named
from gateway.link import VehicleLink
from gateway.position_anchor import PositionAnchor
from gateway.vehicle import ANCHORED_MASK, VELOCITY_YAW_RATE_MASK, Vehicle
from sim_plant.autopilot_emulation import PX4, EmulatedAutopilot, EmulationFaults
from swarm.frames import GeoPoint


@pytest.mark.timeout(10)
def test_the_target_is_the_integral_of_the_commands_while_the_vehicle_follows():
    anchor = PositionAnchor(leash=1.0)
    commands = [(0.0, [1.0, 0.0]), (0.5, [1.0, -2.0]), (0.75, [0.0, 0.0]), (2.0, [0.5, 0.5])]
    expected = np.array([3.0, 4.0])  # the first target is the vehicle's position
    previous_t, previous_u = None, None
    for t, u in commands:
        if previous_t is not None:
            expected = expected + np.array(previous_u) * (t - previous_t)
        # the vehicle is where it was told to be, so the leash never acts
        assert np.allclose(anchor.target(10.0 + t, expected, np.array(u)), expected)
        previous_t, previous_u = t, u
    assert np.allclose(expected, [3.0 + 0.5 + 0.25, 4.0 - 0.5])


@pytest.mark.timeout(10)
def test_a_vehicle_that_does_not_follow_keeps_its_target_on_the_leash_and_a_reset_anchors_it_where_it_is():
    anchor = PositionAnchor(leash=1.0)
    here = np.array([0.0, 0.0])
    anchor.target(0.0, here, np.array([0.0, 3.0]))
    for t in np.arange(0.05, 5.0, 0.05):  # 3 m/s east for 5 s, and the vehicle does not move
        target = anchor.target(t, here, np.array([0.0, 3.0]))
        assert np.linalg.norm(target - here) <= 1.0 + 1e-12
    assert np.allclose(target, [0.0, 1.0])  # at the leash, in the direction it was told to go
    anchor.reset()
    assert np.allclose(anchor.target(6.0, np.array([0.2, 0.3]), np.zeros(2)), [0.2, 0.3])
    assert np.allclose(anchor.target(9.0, np.array([0.9, 0.9]), np.zeros(2)), [0.2, 0.3])  # a hold stays put
    with pytest.raises(ValueError, match="leash must be > 0 m"):
        PositionAnchor(leash=0.0)


@pytest.mark.timeout(10)
@pytest.mark.parametrize("d", [[0.4, -0.2], [1.2, -0.5]], ids=["small", "beyond the leash"])
def test_the_integral_takes_up_a_lasting_velocity_error_and_the_vehicle_ends_on_its_commanded_position(d):
    """A vehicle that flies u + K_p (target - x) + d (its velocity estimate off by -d, or wind) holds
    x = p with I = -d / K_p in steady state - also for |d| > K_p * leash, which the leash alone cannot
    take up - where a proportional loop alone leaves x - p = d / K_p."""
    k_p, d, dt = 0.95, np.array(d), 0.05
    cases = [(0.5, np.zeros(2))] + ([(0.0, d / k_p)] if np.linalg.norm(d) / k_p < 1.0 else [])
    for gain, expected_offset in cases:
        anchor, x = PositionAnchor(leash=1.0, integral_gain=gain, integral_limit=2.0), np.array([5.0, 5.0])
        for step in range(int(60.0 / dt)):  # 60 s of hovering: u = 0, so p stays at the start
            target = anchor.target(step * dt, x, np.zeros(2))
            x = x + (k_p * (target - x) + d) * dt
        assert np.allclose(x - [5.0, 5.0], expected_offset, atol=1e-3)
        assert np.allclose(target - x, -d / k_p, atol=1e-3)  # either way the loop asks for -d


def setpoint(mask: int, x: float, y: float, vx: float, vy: float):
    return mavlink.MAVLink_set_position_target_local_ned_message(0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, mask,
                                                                  x, y, 0.0, vx, vy, 0.0, 0, 0, 0, 0, 0)


@pytest.mark.timeout(10)
def test_the_emulated_px4_flies_the_velocity_plus_its_position_gain_times_the_distance_to_the_target():
    home = np.array([10.0, -5.0])  # the EKF origin in the swarm frame: targets are relative to it
    ap = EmulatedAutopilot(1, PX4, home, GeoPoint(47.0, 8.0), 0.0, 0.0, EmulationFaults(), 0.05)
    ap.mode, ap.armed, ap.height = PX4.guided_mode, True, 5.0
    x = np.array([12.0, -4.0])  # local (2, 1)
    ap.handle(setpoint(ANCHORED_MASK, 3.0, 0.5, 1.0, 0.0), 1.0, None)
    assert np.allclose(ap.horizontal_command(1.0, x), [1.0 + 0.95 * 1.0, 0.95 * -0.5])
    ap.handle(setpoint(VELOCITY_YAW_RATE_MASK, 0.0, 0.0, 0.0, 2.0), 1.05, None)
    assert np.allclose(ap.horizontal_command(1.05, x), [0.0, 2.0])  # velocity only: the target is gone
    ap.handle(setpoint(ANCHORED_MASK & ~0b11 | 0b1, 3.0, 0.5, 1.0, 0.0), 1.1, None)  # x ignored, y used: no such mode
    assert ap.rejected_setpoints == 1


def vehicle_setpoints(autopilot: str) -> tuple[list, list[tuple[float, float]]]:
    """The setpoints a vehicle flying the formation sends on a UDP link for two commands about 0.2 s
    apart, with the (before, after) monotonic times of each send."""
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(5.0)
    vehicle = Vehicle(1, f"udpout:127.0.0.1:{peer.getsockname()[1]}", autopilot_named(autopilot), 1, 5.0,
                      GeoPoint(47.0, 8.0), 0.05, 0.5, 3.0, True, lambda *_: None)
    vehicle.link = VehicleLink(vehicle.url, vehicle.name, 1)  # no sequence thread: the test is the vehicle
    parser = mavlink.MAVLink(None)
    try:
        vehicle.link.heartbeat()
        _, gcs = peer.recvfrom(512)
        mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        peer.sendto(mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0).pack(mav), gcs)
        deadline = time.monotonic() + 5.0
        while vehicle.link.target is None and time.monotonic() < deadline:
            if vehicle.link.wait(0.05):
                vehicle.link.receive()
        vehicle.local = np.array([2.0, 1.0, -5.0])  # LOCAL_POSITION_NED: the vehicle stays here
        vehicle.phase = "formation"
        sent, times = [], []
        for u in ([1.0, 0.0], [0.0, 1.0]):
            before = time.monotonic()
            assert vehicle.command(np.array(u))
            times.append((before, time.monotonic()))
            while (msg := parser.parse_char(peer.recvfrom(512)[0])) is None or \
                    msg.get_type() != "SET_POSITION_TARGET_LOCAL_NED":
                pass
            sent.append(msg)
            time.sleep(0.2)
        return sent, times
    finally:
        vehicle.link.close()
        peer.close()


@pytest.mark.timeout(20)
def test_px4_setpoints_carry_the_integrated_target_and_ardupilot_ones_the_velocity_alone():
    sent, times = vehicle_setpoints("px4")
    assert [m.type_mask for m in sent] == [ANCHORED_MASK, ANCHORED_MASK]
    assert (sent[0].x, sent[0].y) == (2.0, 1.0) and (sent[0].vx, sent[0].vy) == (1.0, 0.0)
    # 1 m/s north from the first send to the second, dt later; the vehicle stayed, so the integral
    # adds K_i (dt * 1 m/s) dt
    gain = autopilot_named("px4").anchor_integral
    lo, hi = times[1][0] - times[0][1], times[1][1] - times[0][0]
    assert lo + gain * lo**2 - 1e-6 <= sent[1].x - 2.0 <= hi + gain * hi**2 + 1e-6 and sent[1].y == 1.0
    sent, _ = vehicle_setpoints("ardupilot")
    assert [m.type_mask for m in sent] == [VELOCITY_YAW_RATE_MASK] * 2 and (sent[1].vx, sent[1].vy) == (0.0, 1.0)
