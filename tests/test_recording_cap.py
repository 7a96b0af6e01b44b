"""The recording stays within its cap: the oldest segments go, the newest messages and every event stay."""

import time

import pytest

from swarm.recording import SEGMENTS, Recorder, read_recording, run_events, segment_paths

from conftest import lone_session

CAP = 40_000  # bytes: segments of 10 kB


@pytest.mark.timeout(60)
def test_a_recording_keeps_its_newest_messages_and_every_event_within_its_cap(tmp_path):
    path = tmp_path / "recording.mcap"
    path.with_name("recording.7.mcap").write_bytes(b"another run's")  # a run's segments are its own
    with lone_session() as session:
        rec = Recorder(session, "t", path, ("agent/*/state",), cap_bytes=CAP)
        rec.note("agent 3", "exited", "status -9")
        for k in range(2000):  # ~110 bytes each: 220 kB in all, five times the cap
            session.put("swarm/t/agent/1/state", k.to_bytes(4, "big") + bytes(60))
            if k == 1000:
                time.sleep(0.2)
                rec.note("agent 3", "restarted", "restart 1 of 5")
        time.sleep(0.5)
        rec.close()
    segments = segment_paths(path)
    assert len(segments) == SEGMENTS - 1 and rec.segments > SEGMENTS  # it rotated, and kept three closed ones
    assert sum(p.stat().st_size for p in [*segments, path]) <= CAP + 2 * 110
    kept = [int.from_bytes(payload[:4], "big") for _, key, payload in read_recording(path) if key.endswith("/state")]
    assert kept == list(range(kept[0], 2000)) and kept[0] > 1000  # the newest, in order, without a gap
    assert [e[1:] for e in run_events(path)] == [["agent 3", "exited", "status -9"],
                                                 ["agent 3", "restarted", "restart 1 of 5"]]
