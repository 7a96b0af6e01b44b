"""Wire format: round trips, and every malformed or hostile payload rejected with its reason."""

import math

import msgpack
import numpy as np
import pytest

from swarm.control.sensed import SensedAgents
from swarm.wire import (SCHEMA_VERSION, CommandMsg, Rejected, StateMsg, StatsMsg, TelemetryMsg, agent_of_key, alive_of_key,
                        check_tick, decode_command, decode_state, decode_stats, decode_telemetry, encode_command,
                        encode_state, encode_stats, encode_telemetry, observe_state)

STATE_FIELDS = ("v", "kind", "id", "k", "t", "status", "n", "vectors", "tracking")


def vec(*values: float) -> bytes:
    return np.array(values, dtype="<f8").tobytes()


def state(**change) -> bytes:
    """A valid state of agent 2 (n = 2, m = 2, q = 8) as a record, with the named fields changed."""
    record = msgpack.unpackb(encode_state(StateMsg(2, 5, 0.1, np.ones(2), np.zeros(2), np.zeros(2), np.ones(2),
                                                   np.arange(16.0), 1)))
    doc = dict(zip(STATE_FIELDS, record))
    doc.update(change)
    return msgpack.packb([doc[f] for f in STATE_FIELDS])


def state_vectors(x=(1.0, 1.0), z=(0.0, 0.0), delta=(0.0, 0.0), u=(1.0, 1.0), theta=tuple(range(16))) -> bytes:
    return vec(*x, *z, *delta, *u, *theta)


def sensed(others: dict[int, tuple[list[float], list[float]]]) -> SensedAgents:
    """SensedAgents of {id: (position, velocity)} (n = 2)."""
    ids = sorted(others)
    return SensedAgents(np.array(ids, dtype=int), np.array([others[j][0] for j in ids], dtype=float).reshape(-1, 2),
                        np.array([others[j][1] for j in ids], dtype=float).reshape(-1, 2))


def test_round_trips():
    st = decode_state(state(), 2, 2, 2, 8)
    assert st.k == 5 and st.t == 0.1 and st.status == 1 and st.tracking is True
    assert decode_state(state(tracking=False), 2, 2, 2, 8).tracking is False
    assert np.array_equal(st.x, [1.0, 1.0]) and np.array_equal(st.z, [0.0, 0.0]) and np.array_equal(st.u, [1.0, 1.0])
    assert np.array_equal(st.theta, np.arange(16.0))
    assert state(vectors=state_vectors()) == state()
    k, t, x, z, status = observe_state(state(), 2)
    assert (k, t, status) == (5, 0.1, 1) and np.array_equal(x, [1.0, 1.0]) and np.array_equal(z, [0.0, 0.0])
    assert decode_stats(encode_stats(StatsMsg(4, {"ticks": 10})), 4).counters == {"ticks": 10}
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
    assert np.array_equal(both.others.margin, [0.0, 0.0])  # measured positions
    reckoned = SensedAgents(np.array([2]), np.array([[1.0, 2.0]]), np.array([[3.0, 4.0]]), np.array([1.25]))
    back = decode_telemetry(encode_telemetry(TelemetryMsg(1, 3, 0.06, np.zeros(2), np.zeros(2), reckoned)), 1, 2, {1, 2})
    assert np.array_equal(back.others.margin, [1.25]) and np.array_equal(back.others.without(2).margin, np.zeros(0))
    negative = SensedAgents(np.array([2]), np.array([[1.0, 2.0]]), np.array([[3.0, 4.0]]), np.array([-0.5]))
    with pytest.raises(Rejected, match="bad_margin"):
        decode_telemetry(encode_telemetry(TelemetryMsg(1, 3, 0.06, np.zeros(2), np.zeros(2), negative)), 1, 2, {1, 2})
    assert np.array_equal(both.others.x, three.x) and np.array_equal(both.others.v, three.v)


@pytest.mark.parametrize("payload, reason", [
    (b"\xc1\x00garbage", "undecodable"),
    (msgpack.packb({"v": SCHEMA_VERSION, "kind": "state"}), "not_a_record"),
    (msgpack.packb([]), "not_a_record"),
    (msgpack.packb([1, 2, 3]), "bad_version"),
    (state(v=99), "bad_version"),
    (state(v=float(SCHEMA_VERSION)), "bad_version"),
    (state(kind="cmd"), "wrong_kind"),
    (msgpack.packb([SCHEMA_VERSION, "state", 2, 5]), "not_a_record"),
    (state(id=3), "id_mismatch"),
    (state(id="2"), "bad_id"),
    (state(id=True), "bad_id"),
    (state(k=-1), "bad_k"),
    (state(k=1.5), "bad_k"),
    (state(t=math.inf), "bad_t"),
    (state(t="0.1"), "bad_t"),
    (state(t=-0.02), "bad_t"),
    (state(n=3), "bad_n"),
    (state(vectors="a"), "bad_vectors"),
    (state(vectors=[1.0, 2.0]), "bad_vectors"),
    (state(vectors=state_vectors()[:-8]), "bad_vectors"),
    (state(vectors=state_vectors() + b"\x00"), "bad_vectors"),
    (state(vectors=state_vectors(z=(float("nan"), 0.0))), "not_finite"),
    (state(vectors=state_vectors(u=(float("inf"), 0.0))), "not_finite"),
    (state(vectors=state_vectors(theta=tuple(range(15)))), "bad_vectors"),
    (state(status=7), "bad_status"),
    (state(status=False), "bad_status"),
    (state(tracking=1), "bad_tracking"),
    (state(tracking=None), "bad_tracking"),
    (state(vectors=vec(*[0.0] * 20000)), "too_large"),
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
    record = msgpack.unpackb(tel({2: ([1.0, 1.0], [0.0, 0.0])}))
    own = vec(0.0, 0.0, 0.0, 0.0)  # x and velocity
    for ids, vectors, reason in (([2], own + vec(1.0, 1.0, 0.0, 0.0), "bad_vectors"),  # no margin
                                 ([2, 2], own + vec(*[1.0] * 8), "bad_others"),  # twice the same
                                 ([True], own + vec(1.0, 1.0, 0.0, 0.0), "bad_others"),
                                 ([2.0], own + vec(1.0, 1.0, 0.0, 0.0), "bad_others"),
                                 ("many", own, "bad_others"),
                                 ([2], own + vec(float("nan"), 1.0, 0.0, 0.0, 0.0), "not_finite"),
                                 ([2], own + vec(1.0, 1.0, 0.0, 0.0, float("inf")), "not_finite")):
        with pytest.raises(Rejected, match=reason):
            decode_telemetry(msgpack.packb(record[:5] + [ids, vectors]), 1, 2, {1, 2})


def test_a_command_and_a_stats_record_are_checked_too():
    cmd = msgpack.unpackb(encode_command(CommandMsg(1, 2, 0.04, np.array([1.0, 2.0]))))
    with pytest.raises(Rejected, match="bad_vectors"):
        decode_command(msgpack.packb(cmd[:5] + [vec(1.0)]), 1, 2)
    with pytest.raises(Rejected, match="wrong_kind"):
        decode_command(encode_stats(StatsMsg(1, {})), 1, 2)
    counters = {"ticks": 10, "messages_received": {"2": 9}, "messages_rejected": {}}
    assert decode_stats(encode_stats(StatsMsg(1, counters)), 1).counters == counters
    for bad in ([1, 2], {"ticks": "x"}, {"ticks": -1}, {"ticks": True}, {"ticks": 1.5}, {"messages_received": {"2": "9"}},
                {"messages_received": {"2": {"3": 1}}}, {"ticks": b"10"}):
        with pytest.raises(Rejected, match="bad_counters"):
            decode_stats(msgpack.packb([SCHEMA_VERSION, "stats", 1, bad]), 1)
    with pytest.raises(Rejected, match="undecodable"):  # a map key that is not a string
        decode_stats(msgpack.packb([SCHEMA_VERSION, "stats", 1, {1: 2}]), 1)


def test_only_an_agent_id_written_as_the_keys_write_it_names_an_agent():
    assert agent_of_key("swarm/s/agent/3/state", "state") == 3
    assert agent_of_key("swarm/s/agent/30/stats", "stats") == 30
    for key in ("swarm/s/agent/03/state", "swarm/s/agent/+3/state", "swarm/s/agent/3_0/state", "swarm/s/agent/\u0663/state",
                "swarm/s/agent/-3/state", "swarm/s/agent/3/cmd", "swarm/s/vehicle/3/state", "swarm/s/agent/3/state/x",
                "other/s/agent/3/state"):
        assert agent_of_key(key, "state") is None, key
    assert alive_of_key("swarm/s/alive/agent/12", "agent") == 12
    for key in ("swarm/s/alive/agent/012", "swarm/s/alive/gateway/0", "swarm/s/alive/agent/1/x", "swarm/s/agent/1/state"):
        assert alive_of_key(key, "agent") is None, key


def test_the_observer_reads_x_and_z_of_any_size_and_rejects_what_cannot_hold_them():
    st = StateMsg(7, 9, 0.5, np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), np.zeros(3), np.zeros(1), np.zeros(4), 0)
    k, t, x, z, status = observe_state(encode_state(st), 7)
    assert (k, t, status) == (9, 0.5, 0) and x.tolist() == [1.0, 2.0, 3.0] and z.tolist() == [4.0, 5.0, 6.0]
    for payload in (state(n=0), state(n=9), state(vectors=vec(1.0, 2.0) + b"\x00")):
        with pytest.raises(Rejected, match="bad_vectors"):
            observe_state(payload, 2)
    for payload, reason in ((state(vectors=state_vectors(theta=(math.nan,) * 16)), "not_finite"), (state(k=-1), "bad_k"),
                            (state(t=math.nan), "bad_t"), (state(status=3), "bad_status"), (state(id=3), "id_mismatch")):
        with pytest.raises(Rejected, match=reason):
            observe_state(payload, 2)


def test_check_tick_rejects_a_replay_and_a_tick_past_the_limit():
    check_tick(5, 5, 7)  # the newest again, or up to the limit, is taken
    check_tick(7, 5, 7)
    for k, reason in ((4, "stale"), (8, "future_tick")):
        with pytest.raises(Rejected) as err:
            check_tick(k, 5, 7)
        assert err.value.reason == reason
