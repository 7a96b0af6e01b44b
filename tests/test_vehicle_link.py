"""The vehicle link on each kind of pymavlink connection string, against a real peer: a UDP socket,
and a serial line (a pseudo-terminal pair)."""

import os
import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gateway.link import LinkError, VehicleLink


def autopilot_heartbeat(system: int) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=1)
    return mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4,
                                mavlink.MAV_STATE_STANDBY).pack(mav)


def received(link: VehicleLink, seconds: float = 5.0) -> list:
    out, deadline = [], time.monotonic() + seconds
    while not out and time.monotonic() < deadline:
        if link.wait(0.05):
            out = link.receive()
    return out


@pytest.mark.timeout(20)
def test_a_serial_link_hears_the_vehicle_and_is_heard(serial_vehicle):
    master, link = serial_vehicle
    os.write(master, autopilot_heartbeat(3))
    msgs = received(link)
    assert [m.get_type() for m in msgs] == ["HEARTBEAT"] and link.target == (3, 1)
    link.heartbeat()  # ours goes out on the line as MAVLink 2 (magic 0xFD)
    assert os.read(master, 280)[:1] == b"\xfd"


@pytest.fixture
def serial_vehicle():
    """The master side of a pseudo-terminal as vehicle 3's autopilot and the link on its serial line."""
    master, slave = os.openpty()
    link = VehicleLink(f"{os.ttyname(slave)},57600", "vehicle 3", 3)
    try:
        yield master, link
    finally:
        link.close()
        os.close(master)
        os.close(slave)


@pytest.mark.timeout(20)
def test_a_serial_link_joins_a_frame_split_across_reads(serial_vehicle):
    master, link = serial_vehicle
    frame = autopilot_heartbeat(3)
    os.write(master, frame[:7])
    assert received(link, 0.5) == []  # half a frame: nothing yet, and nothing thrown away
    os.write(master, frame[7:])
    assert [m.get_type() for m in received(link)] == ["HEARTBEAT"] and link.bad_data == 0


@pytest.mark.timeout(20)
def test_console_text_before_the_first_frame_is_boot_text_and_garbage_after_it_bad_data(serial_vehicle):
    master, link = serial_vehicle
    os.write(master, b"\n\nInit ArduCopter V4.7.0-dev\nFree RAM: 524288\n" + autopilot_heartbeat(3))
    assert [m.get_type() for m in received(link)] == ["HEARTBEAT"]
    assert link.boot_text >= 1 and link.bad_data == 0
    os.write(master, b"\x00garbage\x00" + autopilot_heartbeat(3))
    assert [m.get_type() for m in received(link)] == ["HEARTBEAT"] and link.bad_data >= 1


@pytest.fixture
def udp_vehicle():
    """A UDP socket as vehicle 2's autopilot, the link to it (expecting system 2) and the link's address,
    learnt from its first datagram; both closed after the test."""
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    link = VehicleLink(f"udpout:127.0.0.1:{vehicle.getsockname()[1]}", "vehicle 2", 2)
    try:
        link.heartbeat()  # the vehicle learns where we are from our first datagram
        _, gcs = vehicle.recvfrom(512)
        yield vehicle, link, gcs
    finally:
        link.close()
        vehicle.close()


@pytest.mark.timeout(20)
def test_a_udp_link_names_both_ids_when_the_vehicle_is_another(udp_vehicle):
    vehicle, link, gcs = udp_vehicle
    vehicle.sendto(b"\x00garbage\xfd\x09", gcs)
    vehicle.sendto(autopilot_heartbeat(7), gcs)
    with pytest.raises(LinkError, match="has system id 7, the scenario expects 2"):
        received(link)
    assert link.bad_data >= 1  # the garbage was counted, not raised


@pytest.mark.timeout(20)
def test_a_link_that_cannot_open_is_a_clear_error():
    with pytest.raises(LinkError, match="vehicle 1: cannot open /dev/no-such-tty,57600"):
        VehicleLink("/dev/no-such-tty,57600", "vehicle 1", 1)


@pytest.mark.timeout(20)
def test_a_message_the_dialect_does_not_know_is_counted_as_unknown_not_as_another_system(udp_vehicle):
    vehicle, link, gcs = udp_vehicle
    vehicle.sendto(autopilot_heartbeat(2), gcs)
    assert [m.get_type() for m in received(link)] == ["HEARTBEAT"]
    # PX4's EVENT (id 410), which ardupilotmega lacks: pymavlink gives it system 0
    vehicle.sendto(bytes([0xFD, 4, 0, 0, 0, 2, 1]) + (410).to_bytes(3, "little") + bytes(4) + b"\x00\x00", gcs)
    vehicle.sendto(autopilot_heartbeat(2), gcs)
    assert [m.get_type() for m in received(link)] == ["HEARTBEAT"]
    assert (link.unknown, link.foreign, link.bad_data) == (1, 0, 0)
