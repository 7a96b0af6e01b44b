"""Fuzzing the input paths (hypothesis; ``SWARM_FUZZ_EXAMPLES`` inputs each, 1,000 by default and 10,000
in the full campaign): the wire decoders, the MAVLink datagram
parser and the scenario loader. Nothing crashes - a bad input is a counted rejection or a
ScenarioError - and nothing invalid is accepted: every message a decoder returns is checked against
the record's rules independently of the decoder. The corpus (tests/corpus/wire.json: one input per
outcome of each decoder) is replayed as a regression test."""

import copy
import json
import math
import os
import tomllib
from pathlib import Path

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # the dialect the links speak

from swarm.control.sensed import SensedAgents
from swarm.mavlink_udp import VELOCITY_ONLY_MASK, parse_datagram
from swarm.recording import RecordingError, read_recording
from swarm.scenario import ScenarioError, parse_scenario
from swarm.fault_spec import LINK_KINDS, PROCESS_KINDS, parse_fault
from swarm.wire import (MAX_DETAIL, PHASES, SCHEMA_VERSION, CommandMsg, DenialMsg, Rejected, StateMsg, StatsMsg,
                        TelemetryMsg, VehicleStatusMsg, decode_command, decode_denial, decode_fault, decode_state,
                        decode_stats, decode_status, decode_telemetry, encode_command, encode_denial, encode_fault,
                        encode_state, encode_stats, encode_status, encode_telemetry, flight_time, observe_state)

from conftest import SCENARIOS, write_recording

EXAMPLES = int(os.environ.get("SWARM_FUZZ_EXAMPLES", "1000"))  # the full campaign: 10000 (docs/faults.md)
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
CORPUS = Path(__file__).parent / "corpus" / "wire.json"
SENDER, N, M, Q, KNOWN = 2, 2, 2, 8, {1, 2, 3}
FAULT_KINDS = (*LINK_KINDS, *PROCESS_KINDS, "vehicle_silent")
pytestmark = pytest.mark.timeout(600)


def finite(a: np.ndarray, shape: tuple[int, ...]) -> bool:
    return a.shape == shape and bool(np.isfinite(a).all())


def valid_tick(k, t) -> bool:
    return type(k) is int and k >= 0 and type(t) is float and math.isfinite(t) and t >= 0.0


def check_state(msg: StateMsg) -> None:
    assert msg.id == SENDER and valid_tick(msg.k, msg.t) and -1 <= msg.status <= 2 and type(msg.tracking) is bool
    assert all(finite(v, (N,)) for v in (msg.x, msg.z, msg.delta)) and finite(msg.u, (M,)) and finite(msg.theta, (M * Q,))


def check_observed(out) -> None:
    k, t, x, z, status = out
    assert valid_tick(k, t) and -1 <= status <= 2 and x.shape == z.shape and x.size >= 1
    assert np.isfinite(x).all() and np.isfinite(z).all()


def check_command(msg: CommandMsg) -> None:
    assert msg.id == SENDER and valid_tick(msg.k, msg.t) and finite(msg.u, (M,))


def check_telemetry(msg: TelemetryMsg) -> None:
    others = msg.others
    ids = others.ids.tolist()
    assert msg.id == SENDER and valid_tick(msg.k, msg.t) and finite(msg.x, (N,)) and finite(msg.v, (N,))
    assert len(set(ids)) == len(ids) and set(ids) <= KNOWN - {SENDER}
    assert finite(others.x, (len(ids), N)) and finite(others.v, (len(ids), N)) and (others.margin >= 0.0).all()


def check_stats(msg: StatsMsg) -> None:
    def count(v) -> bool:
        return type(v) is int and v >= 0
    assert msg.id == SENDER and type(msg.counters) is dict
    for key, v in msg.counters.items():
        assert type(key) is str and (count(v) or (type(v) is dict and all(type(a) is str and count(b) for a, b in v.items())))


def check_fault(fault) -> None:
    table = fault.model_dump()
    assert table["kind"] in FAULT_KINDS and math.isfinite(table["start"]) and table["start"] >= 0.0
    for key in ("duration", "restart_after", "gap", "delay", "fraction"):
        if table.get(key) is not None:
            assert math.isfinite(table[key]) and table[key] > 0.0, key
    assert parse_fault(table) == fault  # what was accepted is a valid table again


def check_alarm(msg: DenialMsg) -> None:
    assert all(type(text) is str and len(text) <= MAX_DETAIL for text in (msg.user, msg.action, msg.key))
    assert type(msg.count) is int and msg.count >= 1


def check_status(msg: VehicleStatusMsg) -> None:
    assert msg.id == SENDER and msg.phase in PHASES and type(msg.detail) is str and len(msg.detail) <= MAX_DETAIL
    assert math.isfinite(msg.t) and msg.t >= 0.0


VALID = {  # a valid payload of each kind, from agent / vehicle SENDER
    "state": encode_state(StateMsg(SENDER, 5, 0.1, np.ones(N), np.zeros(N), np.zeros(N), np.ones(M), np.arange(16.0), 1)),
    "cmd": encode_command(CommandMsg(SENDER, 5, 0.1, np.array([1.0, -2.0]))),
    "telemetry": encode_telemetry(TelemetryMsg(SENDER, 5, 0.1, np.zeros(N), np.ones(N), SensedAgents(
        np.array([1, 3]), np.array([[1.0, 2.0], [3.0, 4.0]]), np.zeros((2, N)), np.array([0.0, 0.5])))),
    "stats": encode_stats(StatsMsg(SENDER, {"ticks": 10, "messages_received": {"1": 9}})),
    "status": encode_status(VehicleStatusMsg(SENDER, 1.5, "formation", "")),
    "fault": encode_fault(parse_fault({"kind": "link_loss", "edge": [1, 2], "fraction": 0.2, "start": 0.0, "duration": 5.0})),
    "alarm": encode_denial(DenialMsg("agent-1", "Put (ingress)", "swarm/s/agent/3/state", 4)),
}
DECODERS = {  # name: (decode, independent check of what it accepts, the kind of record it reads)
    "state": (lambda p: decode_state(p, SENDER, N, M, Q), check_state, "state"),
    "observe_state": (lambda p: observe_state(p, SENDER), check_observed, "state"),
    "cmd": (lambda p: decode_command(p, SENDER, M), check_command, "cmd"),
    "telemetry": (lambda p: decode_telemetry(p, SENDER, N, KNOWN), check_telemetry, "telemetry"),
    "stats": (lambda p: decode_stats(p, SENDER), check_stats, "stats"),
    "status": (lambda p: decode_status(p, SENDER), check_status, "status"),
    "fault": (decode_fault, check_fault, "fault"),
    "alarm": (decode_denial, check_alarm, "alarm"),
}

# values a hostile or broken sender could put in any field (msgpack carries integers of 64 bits)
ints = st.integers(min_value=-2**63, max_value=2**64 - 1)
scalars = st.one_of(st.none(), st.booleans(), ints, st.floats(),
                    st.text(max_size=8), st.sampled_from([SENDER, 0, 1, 3, SCHEMA_VERSION, -1]),
                    st.sampled_from(["state", "cmd", "telemetry", "stats", "status", "fault", "alarm"] + list(PHASES)
                                    + list(FAULT_KINDS)))
vectors = st.lists(st.floats(width=64), max_size=40).map(lambda v: np.array(v, dtype="<f8").tobytes())
values = st.recursive(st.one_of(scalars, vectors, st.binary(max_size=64)),
                      lambda inner: st.one_of(st.lists(inner, max_size=6),
                                              st.dictionaries(st.one_of(st.text(max_size=6), ints), inner,
                                                              max_size=4)),
                      max_leaves=12)


@st.composite
def payloads(draw, kind: str) -> bytes:
    """Raw bytes, any msgpack value, or a valid record of ``kind`` with fields replaced, added or dropped."""
    how = draw(st.sampled_from(["bytes", "value", "mutated", "mutated", "mutated"]))
    if how == "bytes":
        return draw(st.binary(max_size=400))
    if how == "value":
        return msgpack.packb(draw(values), use_bin_type=True)
    record = msgpack.unpackb(VALID[kind], raw=False)
    if kind == "fault" and draw(st.booleans()):  # inside the table: its keys and their values
        table = record[3]
        for _ in range(draw(st.integers(1, 3))):
            key = draw(st.sampled_from([*table, "agent", "vehicle", "restart_after", "gap", "delay", "x"]))
            if draw(st.booleans()) or key not in table:
                table[key] = draw(values)
            else:
                del table[key]
        return msgpack.packb(record, use_bin_type=True)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["replace", "replace", "append", "drop"]))
        if op == "replace":
            record[draw(st.integers(0, len(record) - 1))] = draw(values)
        elif op == "append":
            record.append(draw(values))
        elif record:
            record.pop(draw(st.integers(0, len(record) - 1)))
        if not record:
            break
    return msgpack.packb(record, use_bin_type=True)


def outcome(name: str, payload: bytes) -> str:
    """``accepted`` (after the independent check) or the rejection's reason; any other exception fails."""
    decode, check, _ = DECODERS[name]
    try:
        msg = decode(payload)
    except Rejected as err:
        return err.reason
    check(msg)
    return "accepted"


@pytest.mark.parametrize("name", sorted(DECODERS))
def test_a_decoder_rejects_or_accepts_only_what_is_valid(name):
    @FUZZ
    @given(payloads(DECODERS[name][2]))
    def run(payload):
        outcome(name, payload)

    run()
    assert outcome(name, VALID[DECODERS[name][2]]) == "accepted"


def test_the_corpus_keeps_its_outcomes():
    corpus = json.loads(CORPUS.read_text())
    assert set(corpus) == set(DECODERS)
    for name, entries in corpus.items():
        assert len(entries) >= 5, name
        for payload, expected in entries:
            assert outcome(name, bytes.fromhex(payload)) == expected, (name, payload)


TIMED = {"state": 4, "cmd": 4, "telemetry": 4, "status": 3}  # where the record keeps its flight time


@pytest.mark.timeout(300)
def test_the_recorders_flight_time_never_raises_and_reads_what_the_decoders_read():
    @FUZZ
    @given(st.sampled_from(sorted(VALID)).flatmap(payloads))
    def run(payload):
        t = flight_time(payload)
        assert t is None or (type(t) is float and math.isfinite(t))

    run()
    for kind, payload in VALID.items():
        assert flight_time(payload) == (msgpack.unpackb(payload)[TIMED[kind]] if kind in TIMED else None), kind


@FUZZ
@given(st.binary(max_size=300), st.integers(0, 2000))
def test_a_recording_of_any_bytes_is_read_or_refused_by_name(tmp_path_factory, noise, at):
    path = tmp_path_factory.mktemp("rec") / "recording.mcap"
    write_recording(path, [(0.1 * k, f"swarm/s/agent/{k % 3}/stats", VALID["stats"]) for k in range(40)])
    whole = path.read_bytes()
    path.write_bytes(whole[:at] + noise + whole[at + len(noise):])
    try:
        entries = list(read_recording(path))
    except RecordingError as err:
        assert str(path) in str(err)
        return
    assert all(type(t) is float and type(key) is str and type(payload) is bytes for t, key, payload in entries)


MESSAGES = (mavlink.MAVLink_heartbeat_message(2, 3, 0, 0, 4, 3),
            mavlink.MAVLink_local_position_ned_message(1000, 1.0, 2.0, -5.0, 0.1, 0.2, 0.0),
            mavlink.MAVLink_set_position_target_local_ned_message(1000, 1, 1, 1, VELOCITY_ONLY_MASK, 0, 0, 0, 1.0, 2.0, 0.0,
                                                                  0, 0, 0, 0, 0))
FRAMES = [bytes(m.pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))) for m in MESSAGES]


@FUZZ
@given(st.one_of(st.binary(max_size=600),
                 st.tuples(st.sampled_from(range(len(FRAMES))), st.integers(0, 300), st.integers(1, 255)),
                 st.lists(st.sampled_from(range(len(FRAMES))), min_size=1, max_size=4)))
def test_the_mavlink_parser_never_raises_and_takes_no_altered_frame(data):
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    if isinstance(data, bytes):
        good, bad, unknown = parse_datagram(parser, data)
        assert bad >= 0 and unknown >= 0 and all(m.get_type() != "BAD_DATA" and not m.get_type().startswith("UNKNOWN")
                                                  for m in good)
    elif isinstance(data, tuple):  # one byte of a valid frame changed: its checksum no longer holds
        index, at, flip = data
        frame = bytearray(FRAMES[index])
        frame[at % len(frame)] ^= flip
        good, _, _ = parse_datagram(parser, bytes(frame))
        assert good == [], (index, at % len(frame), flip)
    else:  # whole frames back to back: every one of them, in order
        good, bad, unknown = parse_datagram(parser, b"".join(FRAMES[i] for i in data))
        assert bad == unknown == 0 and [m.get_msgId() for m in good] == [MESSAGES[i].get_msgId() for i in data]


SCENARIO = tomllib.loads((SCENARIOS / "rates" / "ring_50hz.toml").read_text())


def paths(doc, prefix=()) -> list[tuple]:
    """Every key path of a document, into tables and arrays."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else []
    for key, value in items:
        out.append((*prefix, key))
        out.extend(paths(value, (*prefix, key)))
    return out


PATHS = paths(SCENARIO)


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(PATHS), st.sampled_from(["replace", "drop", "add"]), values),
                min_size=1, max_size=3))
def test_the_scenario_loader_accepts_a_valid_document_or_names_what_is_wrong(edits):
    doc = copy.deepcopy(SCENARIO)
    for path, op, value in edits:
        parent = doc
        try:
            for key in path[:-1]:
                parent = parent[key]
            if op == "replace":
                parent[path[-1]] = value
            elif op == "drop":
                del parent[path[-1]]
            elif isinstance(parent, dict):
                parent[f"unknown_{len(parent)}"] = value
        except (KeyError, IndexError, TypeError):  # an earlier edit removed or replaced that path
            continue
    try:
        parse_scenario(doc, "fuzzed")
    except ScenarioError as err:
        assert str(err).startswith("fuzzed: ") and len(str(err).splitlines()) >= 2
