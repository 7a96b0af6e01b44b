"""Wire format: Zenoh key expressions and msgpack payloads, with validating decoders.

Keys (``<s>`` is the swarm name, ``<id>`` an agent/vehicle id):

=====================================  ===========  ==========================================
key                                    publisher    payload
=====================================  ===========  ==========================================
``swarm/<s>/agent/<id>/state``         agent        :class:`StateMsg` (x, z, ... of tick k)
``swarm/<s>/agent/<id>/cmd``           agent        :class:`CommandMsg` (velocity command)
``swarm/<s>/agent/<id>/stats``         agent        :class:`StatsMsg` (counters, at exit)
``swarm/<s>/vehicle/<id>/telemetry``   gateway      :class:`TelemetryMsg` (own state, vehicles in range)
``swarm/<s>/alive/<role>/<id>``        every node   liveliness token (no payload)
=====================================  ===========  ==========================================

Every payload is a msgpack map with ``"v"`` (schema version), ``"kind"``, ``"id"`` (sender id,
checked against the key), ``"k"`` (tick index), ``"t"`` (time, s) and its fields; vectors are
msgpack ``bin`` of little-endian float64 values (exact, and cheap to encode and check). The
vehicles in reach of a telemetry message are ``"others": {"ids": [j, ...], "x": bin, "vel": bin}``,
their positions and velocities as row-major (K, n) matrices (schema 2; schema 1 had one entry
per vehicle, which cost the gateway and every agent a few vectors per vehicle and tick). Decoding
checks the version, every type, length and finite value and the sender id, and raises
:class:`Rejected` with a short reason that the receiver counts; nothing malformed reaches the
controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import msgpack
import numpy as np

from swarm.control.sensed import SensedAgents

SCHEMA_VERSION = 2
MAX_PAYLOAD = 65536
MAX_OTHERS = 256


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


def alive_key(swarm: str, role: str, node_id: int | str) -> str:
    return f"swarm/{swarm}/alive/{role}/{node_id}"


@dataclass(slots=True)
class StateMsg:
    """Agent i's state at tick k: plant x (n,) as measured, reference z (n,), and for the record
    the filtered Delta (n,), the command u (m,), theta (m*q,) flattened, and the filter status."""

    id: int
    k: int
    t: float
    x: np.ndarray
    z: np.ndarray
    delta: np.ndarray
    u: np.ndarray
    theta: np.ndarray
    status: int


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


@dataclass(slots=True)
class StatsMsg:
    """Counters of one agent at the end of a run."""

    id: int
    counters: dict[str, Any]


def _pack(kind: str, body: dict[str, Any]) -> bytes:
    return msgpack.packb({**body, "v": SCHEMA_VERSION, "kind": kind}, use_bin_type=True)


def _floats(arr: np.ndarray) -> bytes:
    return np.ascontiguousarray(arr, dtype="<f8").tobytes()


def encode_state(m: StateMsg) -> bytes:
    return _pack("state", {"id": m.id, "k": m.k, "t": m.t, "x": _floats(m.x), "z": _floats(m.z),
                           "delta": _floats(m.delta), "u": _floats(m.u), "theta": _floats(m.theta), "status": m.status})


def encode_command(m: CommandMsg) -> bytes:
    return _pack("cmd", {"id": m.id, "k": m.k, "t": m.t, "u": _floats(m.u)})


def encode_telemetry(m: TelemetryMsg) -> bytes:
    others = {"ids": m.others.ids.tolist(), "x": _floats(m.others.x), "vel": _floats(m.others.v)}
    return _pack("telemetry", {"id": m.id, "k": m.k, "t": m.t, "x": _floats(m.x), "vel": _floats(m.v), "others": others})


def encode_stats(m: StatsMsg) -> bytes:
    return _pack("stats", {"id": m.id, "counters": m.counters})


def _load(payload: bytes, kind: str, sender: int | None) -> dict[str, Any]:
    if len(payload) > MAX_PAYLOAD:
        raise Rejected("too_large")
    try:
        doc = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except Exception:
        raise Rejected("undecodable") from None
    if not isinstance(doc, dict):
        raise Rejected("not_a_map")
    if doc.get("v") != SCHEMA_VERSION:
        raise Rejected("bad_version")
    if doc.get("kind") != kind:
        raise Rejected("wrong_kind")
    msg_id = doc.get("id")
    if not isinstance(msg_id, int) or isinstance(msg_id, bool):
        raise Rejected("bad_id")
    if sender is not None and msg_id != sender:
        raise Rejected("id_mismatch")
    return doc


def _int(doc: dict[str, Any], key: str) -> int:
    val = doc.get(key)
    if not isinstance(val, int) or isinstance(val, bool) or val < 0:
        raise Rejected(f"bad_{key}")
    return val


def _time(doc: dict[str, Any]) -> float:
    val = doc.get("t")
    if not isinstance(val, (int, float)) or isinstance(val, bool) or not math.isfinite(val):
        raise Rejected("bad_t")
    return float(val)


def _floats_of(fields: list[tuple[Any, str, int]]) -> list[np.ndarray]:
    """Decode several float64 vectors at once: ``fields`` lists (raw value, reject reason, size).

    Each raw value must be ``bytes`` of exactly 8 * size; all are joined and checked for finite
    values in one pass (one array, then views into it: decoding is per message, not per vector).
    """
    for raw, reason, size in fields:
        if not isinstance(raw, bytes) or len(raw) != 8 * size:
            raise Rejected(reason)
    flat = np.frombuffer(b"".join(raw for raw, _, _ in fields), dtype="<f8").astype(float)
    if not np.isfinite(flat).all():
        raise Rejected("not_finite")
    out, start = [], 0
    for _, _, size in fields:
        out.append(flat[start:start + size])
        start += size
    return out


def decode_state(payload: bytes, sender: int, n: int, m: int, q: int) -> StateMsg:
    """Validate a state message from agent ``sender`` (n states, m inputs, m*q parameters)."""
    doc = _load(payload, "state", sender)
    status = doc.get("status")
    if not isinstance(status, int) or isinstance(status, bool) or not -1 <= status <= 2:
        raise Rejected("bad_status")
    k, t = _int(doc, "k"), _time(doc)
    x, z, delta, u, theta = _floats_of([(doc.get("x"), "bad_x", n), (doc.get("z"), "bad_z", n),
                                        (doc.get("delta"), "bad_delta", n), (doc.get("u"), "bad_u", m),
                                        (doc.get("theta"), "bad_theta", m * q)])
    return StateMsg(doc["id"], k, t, x, z, delta, u, theta, status)


def decode_command(payload: bytes, sender: int, m: int) -> CommandMsg:
    """Validate a command from agent ``sender``."""
    doc = _load(payload, "cmd", sender)
    k, t = _int(doc, "k"), _time(doc)
    (u,) = _floats_of([(doc.get("u"), "bad_u", m)])
    return CommandMsg(doc["id"], k, t, u)


def decode_telemetry(payload: bytes, sender: int, n: int, known: set[int]) -> TelemetryMsg:
    """Validate telemetry of vehicle ``sender``; every vehicle in ``others`` must be a known one, once."""
    doc = _load(payload, "telemetry", sender)
    raw = doc.get("others")
    if not isinstance(raw, dict):
        raise Rejected("bad_others")
    ids = raw.get("ids")
    if not isinstance(ids, list) or len(ids) > MAX_OTHERS or not set(map(type, ids)) <= {int}:  # no bool, no float
        raise Rejected("bad_others")
    distinct = set(ids)
    if len(distinct) != len(ids) or not distinct <= known or sender in distinct:
        raise Rejected("bad_others")
    k, t = _int(doc, "k"), _time(doc)
    x, v, pos, vel = _floats_of([(doc.get("x"), "bad_x", n), (doc.get("vel"), "bad_vel", n),
                                 (raw.get("x"), "bad_others", n * len(ids)), (raw.get("vel"), "bad_others", n * len(ids))])
    return TelemetryMsg(doc["id"], k, t, x, v, SensedAgents(np.array(ids, dtype=int), pos.reshape(-1, n), vel.reshape(-1, n)))


def decode_stats(payload: bytes, sender: int) -> StatsMsg:
    """Validate an agent's final counters."""
    doc = _load(payload, "stats", sender)
    if not isinstance(doc.get("counters"), dict):
        raise Rejected("bad_counters")
    return StatsMsg(doc["id"], doc["counters"])
