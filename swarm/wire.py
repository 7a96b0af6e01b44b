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
msgpack ``bin`` of little-endian float64 values (exact, and cheap to encode and check). Decoding
checks the version, every type, length and finite value and the sender id, and raises
:class:`Rejected` with a short reason that the receiver counts; nothing malformed reaches the
controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import msgpack
import numpy as np

SCHEMA_VERSION = 1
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
    the inter-agent barrier - the other vehicles in reach of it: ``others`` maps id -> (x, v)."""

    id: int
    k: int
    t: float
    x: np.ndarray
    v: np.ndarray
    others: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)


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
    return _pack("telemetry", {"id": m.id, "k": m.k, "t": m.t, "x": _floats(m.x), "vel": _floats(m.v),
                               "others": [[j, _floats(x), _floats(v)] for j, (x, v) in sorted(m.others.items())]})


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


def _vector(doc: dict[str, Any] | list[Any], key: str | int, size: int) -> np.ndarray:
    val = doc[key] if isinstance(doc, list) else doc.get(key)
    if not isinstance(val, bytes) or len(val) != 8 * size:
        raise Rejected(f"bad_{key}" if isinstance(key, str) else "bad_others")
    arr = np.frombuffer(val, dtype="<f8").astype(float)
    if not np.isfinite(arr).all():
        raise Rejected("not_finite")
    return arr


def decode_state(payload: bytes, sender: int, n: int, m: int, q: int) -> StateMsg:
    """Validate a state message from agent ``sender`` (n states, m inputs, m*q parameters)."""
    doc = _load(payload, "state", sender)
    status = doc.get("status")
    if not isinstance(status, int) or isinstance(status, bool) or not -1 <= status <= 2:
        raise Rejected("bad_status")
    return StateMsg(doc["id"], _int(doc, "k"), _time(doc), _vector(doc, "x", n), _vector(doc, "z", n),
                    _vector(doc, "delta", n), _vector(doc, "u", m), _vector(doc, "theta", m * q), status)


def decode_command(payload: bytes, sender: int, m: int) -> CommandMsg:
    """Validate a command from agent ``sender``."""
    doc = _load(payload, "cmd", sender)
    return CommandMsg(doc["id"], _int(doc, "k"), _time(doc), _vector(doc, "u", m))


def decode_telemetry(payload: bytes, sender: int, n: int, known: set[int]) -> TelemetryMsg:
    """Validate telemetry of vehicle ``sender``; every vehicle in ``others`` must be a known one."""
    doc = _load(payload, "telemetry", sender)
    raw = doc.get("others")
    if not isinstance(raw, list) or len(raw) > MAX_OTHERS:
        raise Rejected("bad_others")
    others: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for entry in raw:
        if (not isinstance(entry, list) or len(entry) != 3 or not isinstance(entry[0], int)
                or entry[0] not in known or entry[0] == sender):
            raise Rejected("bad_others")
        others[entry[0]] = (_vector(entry, 1, n), _vector(entry, 2, n))
    return TelemetryMsg(doc["id"], _int(doc, "k"), _time(doc), _vector(doc, "x", n), _vector(doc, "vel", n), others)


def decode_stats(payload: bytes, sender: int) -> StatsMsg:
    """Validate an agent's final counters."""
    doc = _load(payload, "stats", sender)
    if not isinstance(doc.get("counters"), dict):
        raise Rejected("bad_counters")
    return StatsMsg(doc["id"], doc["counters"])
