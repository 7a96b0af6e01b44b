"""MAVLink over UDP: real datagrams on loopback, bad bytes counted, arrival times from the kernel."""

import time

import pytest

from swarm.mavlink_udp import EndpointPoller, MavlinkUdp


@pytest.mark.timeout(30)
def test_messages_carry_their_arrival_time_however_late_they_are_read():
    vehicle = MavlinkUdp(1, 1, bind=("127.0.0.1", 0))
    gcs = MavlinkUdp(255, 190, peer=("127.0.0.1", vehicle.port))
    try:
        # Linux turns receive timestamps on a moment after the first socket asks (a deferred switch);
        # a datagram that arrives before is stamped when it is read. A real run is long past that:
        # wait until a datagram read 50 ms late shows it.
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            gcs.send(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4))
            time.sleep(0.05)
            stamps = [arrival for arrival, _ in vehicle.receive_stamped()]
            if stamps and time.time() - stamps[0] > 0.03:
                break
        sent = time.time()
        gcs.send(gcs.mav.set_position_target_local_ned_encode(40, 1, 1, 1, 3527, 0, 0, 0, 1.5, -0.5, 0, 0, 0, 0, 0, 0))
        time.sleep(0.3)
        stamped = vehicle.receive_stamped()
        read = time.time()
        assert len(stamped) == 1
        arrival, msg = stamped[0]
        assert msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and msg.time_boot_ms == 40 and msg.vx == 1.5
        assert sent - 0.01 <= arrival <= sent + 0.1  # when the datagram came, not when it was read
        assert read - arrival >= 0.25
        assert vehicle.peer is not None  # learnt from the first datagram
        gcs.sock.sendto(b"\xfd\x09 not mavlink at all", ("127.0.0.1", vehicle.port))
        time.sleep(0.05)
        assert vehicle.receive() == [] and vehicle.bad_datagrams >= 1
    finally:
        vehicle.close()
        gcs.close()


@pytest.mark.timeout(30)
def test_poller_reads_every_waiting_datagram_in_order_and_stops_after_its_passes():
    vehicles = {i: MavlinkUdp(i, 1, bind=("127.0.0.1", 0)) for i in (1, 2)}
    gcs = {i: MavlinkUdp(255, 190, peer=("127.0.0.1", v.port)) for i, v in vehicles.items()}
    poller = EndpointPoller(vehicles)
    try:
        def setpoints(vid: int, stamps: range) -> None:
            for ms in stamps:
                gcs[vid].send(gcs[vid].mav.set_position_target_local_ned_encode(ms, vid, 1, 1, 3527, 0, 0, 0, 1.0, 0, 0,
                                                                                 0, 0, 0, 0, 0))

        setpoints(1, range(0, 60, 20))
        setpoints(2, range(0, 40, 20))
        time.sleep(0.1)
        got = poller.receive(1.0)
        assert [(vid, msg.time_boot_ms) for vid, _, msg in got if vid == 1] == [(1, 0), (1, 20), (1, 40)]
        assert [(vid, msg.time_boot_ms) for vid, _, msg in got if vid == 2] == [(2, 0), (2, 20)]
        assert poller.receive(0.05) == []  # nothing left, and no wait beyond the timeout
        setpoints(1, range(0, 100, 20))
        time.sleep(0.1)
        first = poller.receive(1.0, passes=2)
        rest = poller.receive(1.0)
        assert [msg.time_boot_ms for _, _, msg in first] == [0, 20]
        assert [msg.time_boot_ms for _, _, msg in rest] == [40, 60, 80]
    finally:
        poller.close()
        for ep in [*vehicles.values(), *gcs.values()]:
            ep.close()


def _received(endpoint: MavlinkUdp, seconds: float = 2.0) -> list:
    deadline, out = time.monotonic() + seconds, []
    while not out and time.monotonic() < deadline:
        out = endpoint.receive()
        time.sleep(0.01)
    return out


@pytest.mark.timeout(30)
def test_a_link_with_a_peer_drops_a_strangers_datagrams_and_a_vehicle_follows_only_valid_senders():
    vehicle = MavlinkUdp(2, 1, bind=("127.0.0.1", 0), follow_sender=True)
    gateway = MavlinkUdp(255, 190, peer=("127.0.0.1", vehicle.port))
    stranger = MavlinkUdp(255, 190, peer=("127.0.0.1", gateway.port))
    try:
        report = stranger.mav.local_position_ned_encode(40, 9.0, 9.0, 0.0, 0.0, 0.0, 0.0)
        stranger.send(report)  # a forged report of vehicle 2 into the gateway's socket
        vehicle.peer = ("127.0.0.1", gateway.port)
        vehicle.send(vehicle.mav.local_position_ned_encode(40, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0))
        got = _received(gateway)
        assert [(m.x, m.y) for m in got] == [(1.0, 2.0)] and gateway.strangers == 1
        gateway.send(gateway.mav.heartbeat_encode(6, 8, 0, 0, 4))
        assert _received(vehicle) and vehicle.peer == ("127.0.0.1", gateway.port)
        stranger.sock.sendto(b"\xfd\x09 garbage", ("127.0.0.1", vehicle.port))
        time.sleep(0.05)
        assert vehicle.receive() == [] and vehicle.peer == ("127.0.0.1", gateway.port)  # garbage does not redirect
        stranger.sock.sendto(stranger.mav.heartbeat_encode(6, 8, 0, 0, 4).pack(stranger.mav), ("127.0.0.1", vehicle.port))
        assert _received(vehicle) and vehicle.peer == ("127.0.0.1", stranger.port)  # a restarted gateway is answered
    finally:
        for endpoint in (vehicle, gateway, stranger):
            endpoint.close()
