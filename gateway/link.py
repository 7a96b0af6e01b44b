"""A MAVLink 2 link to one vehicle, opened from a pymavlink connection string.

Connection strings are pymavlink's: ``tcp:HOST:PORT`` (ArduPilot SITL's SERIAL0), ``udpin:HOST:PORT``
(listen: PX4 SITL sends to 14540 + i), ``udpout:HOST:PORT`` (send first: the bundled plant),
``udp:HOST:PORT`` (listen, as pymavlink reads it) and a serial device ``/dev/ttyUSB0,57600``.

The link speaks MAVLink 2 as the ground station (system 255, component 190), takes the target
system and component from the vehicle's first autopilot HEARTBEAT, and drops messages from any other
system on the link. Reading never raises on bad bytes: they are counted.
"""

from __future__ import annotations

import os
import select
import threading
from typing import Any

os.environ.setdefault("MAVLINK20", "1")  # before pymavlink reads it: MAVLink 2 framing

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from swarm.mavlink_udp import parse_datagram  # noqa: E402

GCS_SYSTEM, GCS_COMPONENT = 255, 190
READS_PER_RECEIVE = 64  # reads of one receive call: a datagram, or up to READ_SIZE bytes of a stream, each
READ_SIZE = 4096
DATAGRAM_PREFIXES = ("udp:", "udpin:", "udpout:", "udpbcast:")  # every other link is a byte stream (TCP, serial)


class LinkError(RuntimeError):
    """The link cannot be opened, or the vehicle on it is not the one expected."""


def command_name(command: int) -> str:
    """MAV_CMD_... name of a command id (the id itself when the dialect does not know it)."""
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD {command}"


def result_name(result: int) -> str:
    """MAV_RESULT_... name of a COMMAND_ACK result."""
    entry = mavlink.enums["MAV_RESULT"].get(result)
    return entry.name if entry is not None else f"MAV_RESULT {result}"


def is_autopilot_heartbeat(msg: Any) -> bool:
    """A HEARTBEAT from a vehicle's autopilot (not a ground station, not a companion without one)."""
    return (msg.get_type() == "HEARTBEAT" and msg.type != mavlink.MAV_TYPE_GCS
            and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID)


class VehicleLink:
    """One vehicle's MAVLink link.

    Parameters
    ----------
    url : str
        pymavlink connection string.
    name : str
        What the vehicle is called in errors (``vehicle 3``).
    expected_system : int
        The system id the vehicle must have: a HEARTBEAT from an autopilot with another id is a
        :class:`LinkError` naming both.
    """

    def __init__(self, url: str, name: str, expected_system: int):
        self.url, self.name, self.expected_system = url, name, expected_system
        try:
            self.conn = mavutil.mavlink_connection(url, source_system=GCS_SYSTEM, source_component=GCS_COMPONENT,
                                                   dialect="ardupilotmega", autoreconnect=False, retries=10,
                                                   reconnect_delay=0.5)
        except (OSError, ValueError) as err:
            raise LinkError(f"{name}: cannot open {url}: {err}") from None
        self.conn.robust_parsing = True
        self.mav = self.conn.mav
        self.stream = not url.startswith(DATAGRAM_PREFIXES)
        self.target: tuple[int, int] | None = None
        self.bad_data = 0
        self.boot_text = 0  # bad frames on a stream before its first good one: the console text an
        #                     autopilot prints at boot (ArduPilot SITL's banner on its TCP port)
        self._framed = False
        self.foreign = 0  # messages from another system on the link, dropped
        self.unknown = 0  # messages whose id the dialect lacks (PX4's events interface: 410, 411), dropped
        self.closed = False
        self._send_lock = threading.Lock()

    def fileno(self) -> int:
        return self.conn.fd

    def wait(self, timeout: float) -> bool:
        """Whether bytes are waiting after at most ``timeout`` s."""
        if self.closed:
            return False
        try:
            ready, _, _ = select.select([self.conn.fd], [], [], timeout)
        except (OSError, ValueError):
            self.closed = True
            return False
        return bool(ready)

    def receive(self) -> list[Any]:
        """Every complete message waiting, from the target system only (any autopilot's HEARTBEAT
        before the target is known); bad bytes are counted in ``bad_data``, never raised.

        Raises
        ------
        LinkError
            The first autopilot HEARTBEAT comes from another system id than the expected one.
        """
        out: list[Any] = []
        for _ in range(READS_PER_RECEIVE):
            if not self.wait(0.0):
                break
            try:
                data = self.conn.recv(READ_SIZE)
            except OSError:
                self.closed = True
                break
            if not data:  # readable but empty: the peer closed a stream
                self.closed = self.stream
                break
            raw = data if isinstance(data, bytes) else data.encode("latin-1")
            if self.stream:  # a byte stream: frames run on across reads
                msgs = self._parse_stream(raw)
            else:
                msgs, bad, unknown = parse_datagram(self.mav, raw)
                self.bad_data += bad
                self.unknown += unknown
            out.extend(msg for msg in msgs if self._from_target(msg))
        return out

    def _parse_stream(self, raw: bytes) -> list[Any]:
        try:
            msgs = self.mav.parse_buffer(raw) or []
        except Exception:  # a frame the dialect cannot unpack
            self.bad_data += 1
            return []
        good = []
        for msg in msgs:
            if msg.get_type() != "BAD_DATA":
                good.append(msg)
                self._framed = True
            elif self._framed:
                self.bad_data += 1
            else:
                self.boot_text += 1
        return good

    def _from_target(self, msg: Any) -> bool:
        if isinstance(msg, mavlink.MAVLink_unknown):  # pymavlink gives it no header: not a foreign system
            self.unknown += 1
            return False
        if self.target is None:
            if not is_autopilot_heartbeat(msg):
                return False
            if msg.get_srcSystem() != self.expected_system:
                raise LinkError(f"{self.name} on {self.url}: the autopilot's HEARTBEAT has system id "
                                f"{msg.get_srcSystem()}, the scenario expects {self.expected_system}")
            self.target = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_srcSystem() != self.target[0]:
            self.foreign += 1
            return False
        return True

    def send(self, msg: Any) -> None:
        """Send a message (thread-safe); a failed send marks the link closed instead of raising."""
        with self._send_lock:
            try:
                self.mav.send(msg)
            except OSError:
                self.closed = True

    def heartbeat(self) -> None:
        """Our HEARTBEAT as the controlling ground station (1 Hz keeps the autopilot's GCS link alive)."""
        self.send(self.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                            mavlink.MAV_STATE_ACTIVE))

    def command_long(self, command: int, params: tuple[float, ...], confirmation: int = 0) -> None:
        """COMMAND_LONG to the target (up to seven parameters, the rest 0)."""
        system, component = self.target or (self.expected_system, 1)
        p = [*params, *[0.0] * (7 - len(params))]
        self.send(self.mav.command_long_encode(system, component, command, confirmation, *p))

    def request_interval(self, message_id: int, hz: float) -> None:
        """Ask for a message at ``hz`` with MAV_CMD_SET_MESSAGE_INTERVAL."""
        self.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, (message_id, 1e6 / hz))

    def request_parameter(self, name: str) -> None:
        """PARAM_REQUEST_READ of one parameter by name (the answer is a PARAM_VALUE)."""
        system, component = self.target or (self.expected_system, 1)
        self.send(self.mav.param_request_read_encode(system, component, name.encode(), -1))

    def close(self) -> None:
        self.closed = True
        try:
            self.conn.close()
        except OSError:
            pass
