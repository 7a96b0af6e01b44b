"""A MAVLink 2 endpoint on a UDP socket: encode, send, receive and parse without raising.

Used by the bundled plant (as a vehicle) and by the gateway (as the controlling component).
Velocity-only SET_POSITION_TARGET_LOCAL_NED uses type_mask 3527 (ignore position, acceleration,
yaw, yaw rate); frames are LOCAL_NED.
"""

from __future__ import annotations

import itertools
import select
import socket
import struct
import time
from collections.abc import Mapping
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

VELOCITY_ONLY_MASK = 3527
POSITION_ONLY_MASK = 3576  # SET_POSITION_TARGET_LOCAL_NED type_mask: x, y, z only (hold there)
MAX_DATAGRAM = 4096
MAX_PASSES = 8  # datagrams read per endpoint in one EndpointPoller.receive
DRAIN_PASSES = 64  # passes for a reader that keeps only the newest: a stall's backlog is read at once
SO_TIMESTAMPNS = 35  # Linux (asm-generic/socket.h); Python's socket module does not name it
TIMESPEC = struct.Struct("qq")


class MavlinkUdp:
    """One UDP socket talking MAVLink 2 as (system id, component id).

    Parameters
    ----------
    system_id, component_id : int
    bind : (host, port), optional
        Listen here (a vehicle); the peer address is learnt from the datagrams received.
    peer : (host, port), optional
        Send here, and take datagrams from here only (a ground station or gateway): one from another
        address is counted in ``strangers`` and dropped.
    follow_sender : bool
        Send to the address the latest datagram with a valid message came from, as an autopilot
        answers its ground station's link (so a restarted gateway on a new port is heard); otherwise
        to the first one.
    """

    def __init__(self, system_id: int, component_id: int, bind: tuple[str, int] | None = None,
                 peer: tuple[str, int] | None = None, follow_sender: bool = False):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind or ("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
        self.peer = peer
        self.follow_sender = follow_sender
        self.mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.bad_datagrams = 0
        self.strangers = 0  # datagrams from another address than a given peer, dropped
        self._fixed_peer = peer is not None and not follow_sender

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    def send(self, msg: Any) -> bool:
        """Pack and send; False when no peer is known yet."""
        if self.peer is None:
            return False
        self.sock.sendto(msg.pack(self.mav), self.peer)
        return True

    def receive(self) -> list[Any]:
        """Every complete, valid message waiting on the socket (never raises on bad bytes)."""
        return [msg for _, msg in self.receive_stamped()]

    def receive_stamped(self, limit: int | None = None) -> list[tuple[float, Any]]:
        """Like :meth:`receive`, each message with the kernel's arrival time of its datagram
        (s, the clock of ``time.time()``): exact however late the socket is read. (Linux starts
        stamping a moment after the first socket asks; a datagram before that is stamped when read.)

        ``limit`` reads at most that many datagrams (every waiting one when None).
        """
        out: list[tuple[float, Any]] = []
        for _ in itertools.repeat(None) if limit is None else range(limit):
            try:
                data, ancillary, _, addr = self.sock.recvmsg(MAX_DATAGRAM, socket.CMSG_SPACE(TIMESPEC.size))
            except BlockingIOError:
                return out
            arrival = _arrival_time(ancillary)
            if self._fixed_peer and addr != self.peer:
                self.strangers += 1
                continue
            msgs, bad, unknown = parse_datagram(self.parser, data)
            self.bad_datagrams += bad + unknown
            if msgs and (self.peer is None or self.follow_sender):  # garbage does not redirect the replies
                self.peer = addr
            out.extend((arrival, msg) for msg in msgs)
        return out

    def close(self) -> None:
        self.sock.close()


def parse_datagram(parser: Any, data: bytes) -> tuple[list[Any], int, int]:
    """The valid messages of one datagram, how many bad frames it held and how many frames of a message
    id the dialect does not know (never raises). Those are not messages: their checksum cannot be
    checked without the id's CRC extra (the fuzzer made one of a LOCAL_POSITION_NED by changing its
    id byte); PX4 sends some (its events interface, 410 and 411).

    A datagram carries whole frames, so the parser starts afresh on each: a frame cut short by a
    garbage datagram must not swallow the next datagram's bytes.
    """
    parser.buf, parser.buf_index, parser.have_prefix_error = bytearray(), 0, False
    parser.expected_length = mavlink.HEADER_LEN_V1 + 2
    try:
        msgs = parser.parse_buffer(data) or []
    except Exception:  # a frame the dialect cannot unpack
        return [], 1, 0
    good = [msg for msg in msgs if msg.get_type() != "BAD_DATA" and not isinstance(msg, mavlink.MAVLink_unknown)]
    unknown = sum(isinstance(msg, mavlink.MAVLink_unknown) for msg in msgs)
    return good, len(msgs) - len(good) - unknown, unknown


def _arrival_time(ancillary: list[tuple[int, int, bytes]]) -> float:
    """The kernel's receive timestamp of a datagram (s, ``time.time()`` clock); now if it has none."""
    for level, kind, raw in ancillary:
        if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(raw) == TIMESPEC.size:
            sec, nsec = TIMESPEC.unpack(raw)
            return sec + nsec * 1e-9
    return time.time()


class EndpointPoller:
    """Waits until any of a fixed set of endpoints has data (epoll: the set is registered once, and
    a wait costs what is ready, not how many endpoints there are).

    Parameters
    ----------
    endpoints : Mapping[int, MavlinkUdp]
        Endpoint of each vehicle id.
    """

    def __init__(self, endpoints: Mapping[int, MavlinkUdp]):
        self._epoll = select.epoll()
        self._by_fd: dict[int, tuple[int, MavlinkUdp]] = {}
        for vid, ep in endpoints.items():
            self._epoll.register(ep.sock.fileno(), select.EPOLLIN)
            self._by_fd[ep.sock.fileno()] = (vid, ep)

    def wait(self, timeout: float) -> list[tuple[int, MavlinkUdp]]:
        """(vehicle id, endpoint) of every endpoint with data waiting, after at most ``timeout`` s."""
        return [self._by_fd[fd] for fd, _ in self._epoll.poll(timeout)]

    def receive(self, timeout: float, passes: int = MAX_PASSES) -> list[tuple[int, float, Any]]:
        """Messages that are waiting, after at most ``timeout`` s for the first: (vehicle id,
        arrival time as in :meth:`MavlinkUdp.receive_stamped`, message), each endpoint's in order.

        Each pass reads one datagram of every endpoint the poll reports and polls again without
        waiting, so reading ends on an empty poll rather than on a failed read per endpoint. After
        ``passes`` passes it returns; what is left is reported by the next poll.
        """
        out: list[tuple[int, float, Any]] = []
        ready = self.wait(timeout)
        for _ in range(passes):
            if not ready:
                break
            for vid, ep in ready:
                out.extend((vid, arrival, msg) for arrival, msg in ep.receive_stamped(limit=1))
            ready = self.wait(0.0)
        return out

    def close(self) -> None:
        self._epoll.close()


def heartbeat_message(mav: Any, vehicle: bool) -> Any:
    """A HEARTBEAT as a vehicle (quadrotor, guided, armed) or as the controlling component."""
    if vehicle:
        return mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC,
                                    mavlink.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
                                    4, mavlink.MAV_STATE_ACTIVE)
    return mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE)


def heartbeat(ep: MavlinkUdp, vehicle: bool) -> None:
    """Send a HEARTBEAT (see :func:`heartbeat_message`)."""
    ep.send(heartbeat_message(ep.mav, vehicle))


def three(values: Any) -> list[float]:
    """Pad an n <= 3 vector to the three MAVLink axes."""
    vals = [float(v) for v in values]
    return vals + [0.0] * (3 - len(vals))
