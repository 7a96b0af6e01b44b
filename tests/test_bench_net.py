"""``swarm bench net``: the Zenoh baseline and one short scaling run, checked for shape and sanity."""

import os
import subprocess
from pathlib import Path

import pytest

from swarm.bench.net import SCALE_KEYS, scale_run, zenoh_rtt


def _children_of(pid: int) -> list[str]:
    return subprocess.run(["pgrep", "-P", str(pid)], check=False, capture_output=True, text=True).stdout.split()


@pytest.mark.timeout(300)
def test_zenoh_rtt_and_a_four_agent_run(tmp_path: Path):
    rtt = zenoh_rtt(samples=200)
    assert rtt["p99"] >= rtt["p50"] > 0
    fig = scale_run(4, 4.0, tmp_path)
    assert set(SCALE_KEYS) <= set(fig)
    assert fig["edges"] == 6  # ring of 4 plus 2 chords
    assert fig["msgs_per_s"] > 0 and fig["missed_pct"] >= 0
    assert fig["cpu_pct_per_agent"] > 0 and fig["rss_mb_per_agent"] > 0
    assert fig["chain_latency_ms"]["p99"] >= fig["chain_latency_ms"]["p50"] > 0
    assert (tmp_path / "n4" / "metrics.json").exists()
    assert _children_of(os.getpid()) == []  # echo, router, plant, gateway and agents all gone
