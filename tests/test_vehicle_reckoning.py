"""Where the gateway places a vehicle that stopped reporting: as its autopilot flies it (its last velocity
until the setpoint timeout, then braking to a stop), for the others' pair barrier."""

import numpy as np
import pytest

from gateway.autopilots import autopilot_named
from gateway.vehicle import BRAKING, RECKONING_SPREAD, Report, Vehicle
from swarm.frames import GeoPoint


def silent_vehicle(autopilot: str) -> Vehicle:
    vehicle = Vehicle(1, "udpout:127.0.0.1:9", autopilot_named(autopilot), 1, 5.0, GeoPoint(0.0, 0.0), 0.05, 0.5, 3.0,
                      False, lambda *_: None)
    vehicle.report = Report(100.0, np.array([1.0, 2.0]), np.array([4.0, 0.0]), 5.0)
    return vehicle


@pytest.mark.timeout(10)
@pytest.mark.parametrize("autopilot,timeout", [("ardupilot", 3.0), ("px4", 1.0)])
def test_a_silent_vehicle_flies_on_until_its_timeout_then_brakes_to_a_stop(autopilot, timeout):
    vehicle = silent_vehicle(autopilot)
    spread = RECKONING_SPREAD * 4.0  # m/s of uncertainty: no setpoint heard, so it flies its reported 4 m/s
    x, v, margin = vehicle.reckoned(100.0 + 0.5 * timeout)
    assert np.allclose(x, [1.0 + 4.0 * 0.5 * timeout, 2.0]) and np.allclose(v, [4.0, 0.0])
    assert np.isclose(margin, spread * 0.5 * timeout)
    stop = 4.0 / BRAKING  # s from 4 m/s to rest
    x, v, margin = vehicle.reckoned(100.0 + timeout + stop / 2)
    assert np.allclose(v, [2.0, 0.0])  # half way through braking, at half the speed
    assert np.allclose(x, [1.0 + 4.0 * timeout + (4.0 + 2.0) / 2 * stop / 2, 2.0])
    assert np.isclose(margin, spread * (x[0] - 1.0) / 4.0)  # it grows with the distance reckoned
    for later in (timeout + stop, timeout + stop + 60.0):  # at rest where v^2 / 2a beyond the timeout's point
        x, v, margin = vehicle.reckoned(100.0 + later)
        assert np.allclose(x, [1.0 + 4.0 * timeout + 4.0**2 / (2 * BRAKING), 2.0]) and np.allclose(v, 0.0)
        assert np.isclose(margin, spread * (timeout + stop / 2))  # and stops growing once it is at rest


@pytest.mark.timeout(10)
def test_the_vehicles_own_timeout_counts_when_it_told_it():
    vehicle = silent_vehicle("ardupilot")
    vehicle.params["GUID_TIMEOUT"] = 1.5
    x, _, _ = vehicle.reckoned(100.0 + 10.0)
    assert np.allclose(x, [1.0 + 4.0 * 1.5 + 4.0**2 / (2 * BRAKING), 2.0])


@pytest.mark.timeout(10)
def test_it_flies_on_at_its_last_setpoint_not_at_the_speed_it_last_reported():
    vehicle = silent_vehicle("ardupilot")
    vehicle.report = Report(100.0, np.array([1.0, 2.0]), np.array([2.0, 0.0]), 5.0)  # still speeding up
    vehicle.sent.append((99.99, np.array([0.0, 3.0])))  # the setpoint it heard
    vehicle.sent.append((100.5, np.array([0.0, -3.0])))  # sent after it fell silent: never heard
    x, v, margin = vehicle.reckoned(101.0)
    assert np.allclose(x, [1.0, 2.0 + 3.0]) and np.allclose(v, [0.0, 3.0])
    # it flew 2 m/s north when last heard of, told 3 m/s east: both the share of 3 m/s and that gap count
    assert np.isclose(margin, (RECKONING_SPREAD * 3.0 + np.hypot(2.0, -3.0)) * 1.0)
