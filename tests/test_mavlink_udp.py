"""MAVLink over UDP: real datagrams on loopback, bad bytes counted, arrival times from the kernel."""

import time

import pytest

from swarm.mavlink_udp import MavlinkUdp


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
