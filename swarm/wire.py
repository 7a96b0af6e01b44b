"""Wire format: Zenoh key expressions and msgpack payloads, with validating decoders.

Keys (``<s>`` is the swarm name, ``<id>`` an agent/vehicle id):

=====================================  ===========  ==========================================
key                                    publisher    payload
=====================================  ===========  ==========================================
``swarm/<s>/agent/<id>/state``         agent        :class:`StateMsg` (x, z, ... of tick k)
``swarm/<s>/agent/<id>/cmd``           agent        :class:`CommandMsg` (velocity command)
``swarm/<s>/agent/<id>/stats``         agent        :class:`StatsMsg` (counters, every second and at exit)
``swarm/<s>/gateway/stats``            gateway      :class:`StatsMsg` of id 0 (counters, every second and at exit)
``swarm/<s>/vehicle/<id>/telemetry``   gateway      :class:`TelemetryMsg` (own state, vehicles in range)
``swarm/<s>/vehicle/<id>/status``      gateway      :class:`VehicleStatusMsg` (flight phase, on change and 1 Hz)
``swarm/<s>/alive/<role>/<id>``        every node   liveliness token (no payload)
``swarm/<s>/fault``                    swarm run    queryable: ``swarm fault`` asks it to inject a fault
``swarm/<s>/fault/live``               swarm run    a fault injected now, for the agents and the gateway
``swarm/<s>/alarm``                    router       :class:`DenialMsg`: a client denied by access control
=====================================  ===========  ==========================================

Every payload is a msgpack array, a record of fixed fields in a fixed order that begins with the
schema version, the kind and the sender id (checked against the key):

=============  ==================================================================================
kind           record
=============  ==================================================================================
``state``      ``[5, "state", id, k, t, status, n, vectors, tracking]``: x, z, Delta (n each), u (m),
               theta (m q); tracking a bool (false: the neighbours leave this agent out)
``cmd``        ``[5, "cmd", id, k, t, vectors]``: u (m)
``telemetry``  ``[5, "telemetry", id, k, t, ids, vectors]``: x, velocity (n each), then the positions
               and the velocities of the K vehicles ``ids`` in reach, each a row-major (K, n) matrix,
               then their margins (K; m, >= 0: how far from that position a reckoned one can be)
``stats``      ``[5, "stats", id, counters]``
``status``     ``[5, "status", id, t, phase, detail]``: one of :data:`PHASES`, and why (free text)
``fault``      ``[5, "fault", 0, table]``: a ``[[faults]]`` table (:mod:`swarm.fault_spec`)
``alarm``      ``[5, "alarm", 0, user, action, key, count]``: the router denied ``user`` ``action`` (as
               Zenoh names it: ``Put (ingress)``, ...) on ``key``, ``count`` times so far
=============  ==================================================================================

``k`` is the tick index, ``t`` the time (s), ``vectors`` one msgpack ``bin`` of little-endian
float64 values (exact, and cheap to encode and check). Schema 5 adds ``tracking`` to the state of
schema 4, which added the margins to the telemetry of schema 3. A record with one ``bin`` (schema 3 on) because decoding is work that every agent does for every message of every tick: a state decodes in
about half the time of schema 2's map with one ``bin`` per vector (and schema 2 had cut the
telemetry of schema 1, one entry per vehicle in reach). The state carries n so that an observer
without the scenario (``swarm monitor``) can read x and z. Decoding checks the version, every type,
length and finite value and the sender id, and raises :class:`Rejected` with a short reason that
the receiver counts; nothing malformed reaches the controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import msgpack
import numpy as np

from swarm.control.sensed import SensedAgents
from swarm.fault_spec import FaultError, FaultSpec, parse_fault

SCHEMA_VERSION = 5
MAX_PAYLOAD = 65536
MAX_OTHERS = 256
FUTURE_TICKS = 2  # how far past the receiver's newest reference tick a message's tick may be


class Rejected(ValueError):
    """A message that is dropped; ``reason`` is the counter it goes to."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


def state_key(swarm: str, agent_id: int) -> str:
    return f"swarm/{swarm}/agent/{agent_id}/state"


def command_key(swarm: str, agent_id: int) -> str:
    return f"swarm/{swarm}/agent/{agent_id}/cmd"


def stats_key(swarm: str, agent_id: int) -> str:
    return f"swarm/{swarm}/agent/{agent_id}/stats"


def telemetry_key(swarm: str, vehicle_id: int) -> str:
    return f"swarm/{swarm}/vehicle/{vehicle_id}/telemetry"


def status_key(swarm: str, vehicle_id: int) -> str:
    return f"swarm/{swarm}/vehicle/{vehicle_id}/status"


def gateway_stats_key(swarm: str) -> str:
    return f"swarm/{swarm}/gateway/stats"


def alarm_key(swarm: str) -> str:
    return f"swarm/{swarm}/alarm"


def fault_request_key(swarm: str) -> str:
    return f"swarm/{swarm}/fault"


def live_fault_key(swarm: str) -> str:
    return f"swarm/{swarm}/fault/live"


def alive_key(swarm: str, role: str, node_id: int | str) -> str:
    return f"swarm/{swarm}/alive/{role}/{node_id}"


def _node_id(text: str) -> int | None:
    """The id ``text`` spells as the key functions write ids, or None (``03``, ``+3``, ``3_0`` spell none)."""
    return int(text) if text.isascii() and text.isdigit() and text == str(int(text)) else None


def agent_of_key(key: str, kind: str) -> int | None:
    """The agent id of a key ``swarm/<s>/agent/<id>/<kind>``, or None for any other key."""
    parts = key.split("/")
    if len(parts) != 5 or parts[0] != "swarm" or parts[2] != "agent" or parts[4] != kind:
        return None
    return _node_id(parts[3])


def vehicle_of_key(key: str, kind: str) -> int | None:
    """The vehicle id of a key ``swarm/<s>/vehicle/<id>/<kind>``, or None for any other key."""
    parts = key.split("/")
    if len(parts) != 5 or parts[0] != "swarm" or parts[2] != "vehicle" or parts[4] != kind:
        return None
    return _node_id(parts[3])


def alive_of_key(key: str, role: str) -> int | None:
    """The node id of a liveliness key ``swarm/<s>/alive/<role>/<id>``, or None for any other key."""
    parts = key.split("/")
    if len(parts) != 5 or parts[0] != "swarm" or parts[2] != "alive" or parts[3] != role:
        return None
    return _node_id(parts[4])


@dataclass(slots=True)
class StateMsg:
    """Agent i's state at tick k: plant x (n,) as measured, reference z (n,), whether it tracks its
    reference (its neighbours leave it out when not), and for the record the filtered Delta (n,), the
    command u (m,), theta (m*q,) flattened, and the filter status."""

    id: int
    k: int
    t: float
    x: np.ndarray
    z: np.ndarray
    delta: np.ndarray
    u: np.ndarray
    theta: np.ndarray
    status: int
    tracking: bool = True


@dataclass(slots=True)
class CommandMsg:
    """Velocity command u (m,) of agent i for tick k (to hold until the next)."""

    id: int
    k: int
    t: float
    u: np.ndarray


@dataclass(slots=True)
class TelemetryMsg:
    """Vehicle i's measured state x (n,) and velocity v (n,) at tick k, and - when the swarm uses
    the inter-agent barrier - the other vehicles in reach of it (none otherwise)."""

    id: int
    k: int
    t: float
    x: np.ndarray
    v: np.ndarray
    others: SensedAgents


PHASES = ("connecting", "estimator", "mode", "arming", "takeoff", "airborne", "formation", "holding", "landing",
          "landed", "lost", "failed")
"""A flown vehicle's phases, in flight order; ``holding`` (zero velocity, altitude held: its command is
older than the age limit or its agent is gone), ``lost`` (no HEARTBEAT) and ``failed`` (a step of the
sequence failed; ``detail`` says which and why) can come at any point."""
MAX_DETAIL = 500


@dataclass(slots=True)
class VehicleStatusMsg:
    """Vehicle i's flight phase at time t (s since its gateway started), with the reason in ``detail``."""

    id: int
    t: float
    phase: str
    detail: str


@dataclass(slots=True)
class StatsMsg:
    """Counters of one agent (or of the gateway, id 0) so far."""

    id: int
    counters: dict[str, Any]


@dataclass(slots=True)
class DenialMsg:
    """What the router's access control refused a client: ``user`` may not do ``action`` on ``key``
    (``count`` times so far)."""

    user: str
    action: str
    key: str
    count: int


def _floats(*arrays: np.ndarray) -> bytes:
    """The arrays' values, each flattened row-major, as one little-endian float64 ``bin``."""
    return np.concatenate(arrays, axis=None, dtype="<f8").tobytes()


def _pack(kind: str, *fields: Any) -> bytes:
    return msgpack.packb([SCHEMA_VERSION, kind, *fields], use_bin_type=True)


def encode_state(m: StateMsg) -> bytes:
    return _pack("state", m.id, m.k, m.t, m.status, m.x.size, _floats(m.x, m.z, m.delta, m.u, m.theta), m.tracking)


def encode_command(m: CommandMsg) -> bytes:
    return _pack("cmd", m.id, m.k, m.t, _floats(m.u))


def encode_telemetry(m: TelemetryMsg) -> bytes:
    others = m.others
    return _pack("telemetry", m.id, m.k, m.t, others.ids.tolist(), _floats(m.x, m.v, others.x, others.v, others.margin))


def encode_stats(m: StatsMsg) -> bytes:
    return _pack("stats", m.id, m.counters)


def encode_status(m: VehicleStatusMsg) -> bytes:
    return _pack("status", m.id, m.t, m.phase, m.detail[:MAX_DETAIL])


def encode_denial(m: DenialMsg) -> bytes:
    return _pack("alarm", 0, m.user[:MAX_DETAIL], m.action[:MAX_DETAIL], m.key[:MAX_DETAIL], m.count)


def encode_fault(fault: FaultSpec) -> bytes:
    return _pack("fault", 0, fault.model_dump(mode="json"))


def _record(payload: bytes, kind: str, length: int, sender: int) -> list[Any]:
    """The msgpack record of ``kind`` in ``payload``, with its version, kind, length and sender id checked."""
    if len(payload) > MAX_PAYLOAD:
        raise Rejected("too_large")
    try:
        doc = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except Exception:
        raise Rejected("undecodable") from None
    if type(doc) is not list or not doc:
        raise Rejected("not_a_record")
    if doc[0] != SCHEMA_VERSION or type(doc[0]) is not int:
        raise Rejected("bad_version")
    if len(doc) < 2 or doc[1] != kind:
        raise Rejected("wrong_kind")
    if len(doc) != length:
        raise Rejected("not_a_record")
    msg_id = doc[2]
    if type(msg_id) is not int:  # not a bool either
        raise Rejected("bad_id")
    if msg_id != sender:
        raise Rejected("id_mismatch")
    return doc


def check_tick(k: int, newest: int, limit: int) -> None:
    """Reject tick k of a message that is older than the newest taken in from the same source
    (``stale``: a replay) or beyond ``limit`` (``future_tick``: a forged tick that would make every
    real one look stale)."""
    if k > limit:
        raise Rejected("future_tick")
    if k < newest:
        raise Rejected("stale")


def _tick(val: Any) -> int:
    if type(val) is not int or val < 0:
        raise Rejected("bad_k")
    return val


def _time(val: Any) -> float:
    if type(val) not in (float, int) or not math.isfinite(val) or val < 0:
        raise Rejected("bad_t")
    return float(val)


def _status(val: Any) -> int:
    """A filter status code (-1 off, 0 inactive, 1 solved, 2 infeasible)."""
    if type(val) is not int or not -1 <= val <= 2:
        raise Rejected("bad_status")
    return val


def _vectors(raw: Any, size: int) -> np.ndarray:
    """``size`` float64 values from one ``bin`` of exactly 8 * size bytes, every one finite, shape (size,)."""
    if type(raw) is not bytes or len(raw) != 8 * size:
        raise Rejected("bad_vectors")
    flat = np.frombuffer(raw, dtype="<f8").astype(float)
    if not np.isfinite(flat).all():
        raise Rejected("not_finite")
    return flat


def decode_state(payload: bytes, sender: int, n: int, m: int, q: int) -> StateMsg:
    """Validate a state message from agent ``sender`` (n states, m inputs, m*q parameters)."""
    _, _, msg_id, k, t, status, dims, raw, tracking = _record(payload, "state", 9, sender)
    status = _status(status)
    if dims != n or type(dims) is not int:
        raise Rejected("bad_n")
    if type(tracking) is not bool:
        raise Rejected("bad_tracking")
    k, t = _tick(k), _time(t)
    flat = _vectors(raw, 3 * n + m + m * q)
    return StateMsg(msg_id, k, t, flat[:n], flat[n:2 * n], flat[2 * n:3 * n], flat[3 * n:3 * n + m], flat[3 * n + m:],
                    status, tracking)


def observe_state(payload: bytes, sender: int) -> tuple[int, float, np.ndarray, np.ndarray, int]:
    """Tick k, time t (s), x (n,), z (n,) and filter status of a state message from agent
    ``sender``, for an observer that does not know the scenario (n comes from the record; the
    vectors after x and z are only checked to be whole finite float64 values)."""
    _, _, _, k, t, status, dims, raw, _ = _record(payload, "state", 9, sender)
    status = _status(status)
    if type(dims) is not int or dims < 1 or type(raw) is not bytes or len(raw) % 8 or len(raw) < 24 * dims:
        raise Rejected("bad_vectors")
    flat = _vectors(raw, len(raw) // 8)
    return _tick(k), _time(t), flat[:dims], flat[dims:2 * dims], status


RECORD_FIELDS = {  # the fields of each kind's record, in order (the table above)
    "state": ("version", "kind", "id", "k", "t", "status", "n", "vectors", "tracking"),
    "cmd": ("version", "kind", "id", "k", "t", "vectors"),
    "telemetry": ("version", "kind", "id", "k", "t", "ids", "vectors"),
    "stats": ("version", "kind", "id", "counters"),
    "status": ("version", "kind", "id", "t", "phase", "detail"),
    "fault": ("version", "kind", "id", "table"),
    "alarm": ("version", "kind", "id", "user", "action", "key", "count"),
}
_TIME_FIELD = {kind: fields.index("t") for kind, fields in RECORD_FIELDS.items() if "t" in fields}


def flight_time(payload: bytes) -> float | None:
    """The flight time (s) a state, command, telemetry or status message carries; None for a message
    of another kind or one that cannot be read (nothing is checked beyond that field)."""
    try:
        doc = msgpack.unpackb(payload, raw=False)
    except ValueError:  # msgpack's errors
        return None
    if type(doc) is not list or len(doc) < 2 or type(doc[1]) is not str or (at := _TIME_FIELD.get(doc[1])) is None \
            or len(doc) <= at:
        return None
    t = doc[at]
    return float(t) if type(t) in (int, float) and math.isfinite(t) else None


def decode_command(payload: bytes, sender: int, m: int) -> CommandMsg:
    """Validate a command from agent ``sender``."""
    _, _, msg_id, k, t, raw = _record(payload, "cmd", 6, sender)
    return CommandMsg(msg_id, _tick(k), _time(t), _vectors(raw, m))


def decode_telemetry(payload: bytes, sender: int, n: int, known: set[int]) -> TelemetryMsg:
    """Validate telemetry of vehicle ``sender``; every vehicle in ``others`` must be a known one, once."""
    _, _, msg_id, k, t, ids, raw = _record(payload, "telemetry", 7, sender)
    if type(ids) is not list or len(ids) > MAX_OTHERS or not set(map(type, ids)) <= {int}:  # no bool, no float
        raise Rejected("bad_others")
    distinct = set(ids)
    if len(distinct) != len(ids) or not distinct <= known or sender in distinct:
        raise Rejected("bad_others")
    k, t = _tick(k), _time(t)
    count = len(ids)
    flat = _vectors(raw, 2 * n * (1 + count) + count)
    others = flat[2 * n:2 * n * (1 + count)].reshape(2, count, n)  # positions, then velocities
    margin = flat[2 * n * (1 + count):]
    if (margin < 0.0).any():
        raise Rejected("bad_margin")
    return TelemetryMsg(msg_id, k, t, flat[:n], flat[n:2 * n],
                        SensedAgents(np.array(ids, dtype=int), others[0], others[1], margin))


def decode_stats(payload: bytes, sender: int) -> StatsMsg:
    """Validate an agent's (the gateway's: ``sender`` 0) counters: names to counts (ints >= 0) or to maps of names to counts."""
    _, _, msg_id, counters = _record(payload, "stats", 4, sender)
    if type(counters) is not dict or not all(type(key) is str and (_is_count(v) or _is_counts(v))
                                             for key, v in counters.items()):
        raise Rejected("bad_counters")
    return StatsMsg(msg_id, counters)


def decode_status(payload: bytes, sender: int) -> VehicleStatusMsg:
    """Validate a vehicle status from the gateway about vehicle ``sender``."""
    _, _, msg_id, t, phase, detail = _record(payload, "status", 6, sender)
    if type(phase) is not str or phase not in PHASES:
        raise Rejected("bad_phase")
    if type(detail) is not str or len(detail) > MAX_DETAIL:
        raise Rejected("bad_detail")
    return VehicleStatusMsg(msg_id, _time(t), phase, detail)


def decode_denial(payload: bytes) -> DenialMsg:
    """Validate a router's alarm: three short strings and a count >= 1."""
    _, _, _, user, action, key, count = _record(payload, "alarm", 7, 0)
    if not all(type(text) is str and len(text) <= MAX_DETAIL for text in (user, action, key)):
        raise Rejected("bad_detail")
    if not _is_count(count) or count == 0:
        raise Rejected("bad_counters")
    return DenialMsg(user, action, key, count)


def decode_fault(payload: bytes) -> FaultSpec:
    """Validate a fault (:func:`swarm.fault_spec.parse_fault`); a bad table is ``bad_fault``."""
    _, _, _, table = _record(payload, "fault", 4, 0)
    try:
        return parse_fault(table)
    except FaultError:
        raise Rejected("bad_fault") from None


def _is_count(val: Any) -> bool:
    return type(val) is int and val >= 0


def _is_counts(val: Any) -> bool:
    """A map of names to counts (ints >= 0), as ``messages_received`` and ``messages_rejected`` are."""
    return type(val) is dict and all(type(key) is str and _is_count(v) for key, v in val.items())
