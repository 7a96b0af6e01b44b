"""Wire format: round trips, and every malformed or hostile payload rejected with its reason."""

import math

import msgpack
import numpy as np
import pytest

from swarm.control.sensed import SensedAgents
from swarm.wire import (CommandMsg, Rejected, StateMsg, TelemetryMsg, decode_command, decode_state, decode_telemetry,
                        encode_command, encode_state, encode_telemetry)


def vec(*values: float) -> bytes:
    return np.array(values, dtype="<f8").tobytes()


def state(**change) -> bytes:
    doc = msgpack.unpackb(encode_state(StateMsg(2, 5, 0.1, np.ones(2), np.zeros(2), np.zeros(2), np.ones(2), np.arange(16.0), 1)))
    doc.update(change)
    return msgpack.packb(doc)


def sensed(others: dict[int, tuple[list[float], list[float]]]) -> SensedAgents:
    """SensedAgents of {id: (position, velocity)} (n = 2)."""
    ids = sorted(others)
    return SensedAgents(np.array(ids, dtype=int), np.array([others[j][0] for j in ids], dtype=float).reshape(-1, 2),
                        np.array([others[j][1] for j in ids], dtype=float).reshape(-1, 2))


def test_round_trips():
    st = decode_state(state(), 2, 2, 2, 8)
    assert st.k == 5 and np.array_equal(st.theta, np.arange(16.0)) and st.status == 1
    tel = decode_telemetry(encode_telemetry(TelemetryMsg(3, 7, 0.14, np.array([1.5, -2.0]), np.array([0.1, 0.2]),
                                                         SensedAgents.nobody(2))), 3, 2, {3})
    assert np.array_equal(tel.v, [0.1, 0.2]) and len(tel.others) == 0 and tel.others.x.shape == (0, 2)
    cmd = decode_command(encode_command(CommandMsg(1, 2, 0.04, np.array([1.0, 2.0]))), 1, 2)
    assert np.array_equal(cmd.u, [1.0, 2.0])
    near = decode_telemetry(encode_telemetry(TelemetryMsg(1, 3, 0.06, np.zeros(2), np.zeros(2),
                                                          sensed({2: ([1.0, 1.0], [0.0, 0.0])}))), 1, 2, {1, 2, 3})
    assert near.others.ids.tolist() == [2] and np.array_equal(near.others.x, [[1.0, 1.0]])
    three = sensed({2: ([1.0, 2.0], [3.0, 4.0]), 5: ([-1.0, 0.5], [0.0, -2.0])})
    both = decode_telemetry(encode_telemetry(TelemetryMsg(1, 3, 0.06, np.zeros(2), np.zeros(2), three)), 1, 2, {1, 2, 5})
    assert both.others.ids.tolist() == [2, 5]
    assert np.array_equal(both.others.x, three.x) and np.array_equal(both.others.v, three.v)


@pytest.mark.parametrize("payload, reason", [
    (b"\xc1\x00garbage", "undecodable"),
    (msgpack.packb([1, 2, 3]), "not_a_map"),
    (state(v=99), "bad_version"),
    (state(kind="cmd"), "wrong_kind"),
    (state(id=3), "id_mismatch"),
    (state(id="2"), "bad_id"),
    (state(k=-1), "bad_k"),
    (state(k=1.5), "bad_k"),
    (state(t=math.inf), "bad_t"),
    (state(x="a"), "bad_x"),
    (state(x=[1.0, 2.0]), "bad_x"),
    (state(x=vec(1.0)), "bad_x"),
    (state(x=vec(1.0, 2.0) + b"\x00"), "bad_x"),
    (state(z=vec(float("nan"), 0.0)), "not_finite"),
    (state(u=vec(float("inf"), 0.0)), "not_finite"),
    (state(theta=vec(*[0.0] * 15)), "bad_theta"),
    (state(status=7), "bad_status"),
    (state(x=vec(*[0.0] * 20000)), "too_large"),
])
def test_state_rejections(payload, reason):
    with pytest.raises(Rejected) as info:
        decode_state(payload, 2, 2, 2, 8)
    assert info.value.reason == reason


def test_telemetry_rejects_unknown_vehicles_itself_and_bad_entries():
    def tel(others):
        return encode_telemetry(TelemetryMsg(1, 3, 0.06, np.zeros(2), np.zeros(2), sensed(others)))

    for payload in (tel({9: ([1.0, 1.0], [0.0, 0.0])}), tel({1: ([1.0, 1.0], [0.0, 0.0])})):
        with pytest.raises(Rejected, match="bad_others"):
            decode_telemetry(payload, 1, 2, {1, 2})
    doc = msgpack.unpackb(tel({2: ([1.0, 1.0], [0.0, 0.0])}))
    for others in ({"ids": [2], "x": vec(1.0), "vel": vec(0.0, 0.0)},  # a short matrix
                   {"ids": [2, 2], "x": vec(1.0, 1.0, 1.0, 1.0), "vel": vec(0.0, 0.0, 0.0, 0.0)},  # twice the same
                   {"ids": [True], "x": vec(1.0, 1.0), "vel": vec(0.0, 0.0)},
                   {"ids": [2]}, [[2, vec(1.0, 1.0), vec(0.0, 0.0)]], "many"):
        doc["others"] = others
        with pytest.raises(Rejected, match="bad_others"):
            decode_telemetry(msgpack.packb(doc), 1, 2, {1, 2})
    doc["others"] = {"ids": [2], "x": vec(float("nan"), 1.0), "vel": vec(0.0, 0.0)}
    with pytest.raises(Rejected, match="not_finite"):
        decode_telemetry(msgpack.packb(doc), 1, 2, {1, 2})
