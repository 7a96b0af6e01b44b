"""The ``swarm`` command run as a user runs it: as a subprocess, checking what it prints and writes."""

import json
import subprocess
import sys
from pathlib import Path

import msgpack
import numpy as np
import pytest

from conftest import SCENARIOS, write_recording
from swarm.scenario import load_scenario
from swarm.wire import StateMsg, StatsMsg, encode_state, encode_stats

RING = SCENARIOS / "paper" / "ring_adaptive_filter.toml"


def swarm(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.timeout(150)
def test_sim_writes_metrics_series_and_plots(tmp_path: Path):
    out = tmp_path / "run"
    proc = swarm("sim", str(RING), "--out", str(out), "--set", "simulation.duration=2")
    assert proc.returncode == 0, proc.stderr
    assert "t =    1.0 s" in proc.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("safe", "min_h", "min_h_per_agent", "collided_agents", "final_formation_error",
                "settled_formation_error", "settle_time_5pct", "settle_time_1pct", "min_interagent_distance",
                "max_abs_u", "qp_solves", "qp_infeasible", "diverged", "final_positions"):
        assert key in metrics
    assert set(metrics["final_positions"]) == {"1", "2", "3", "4"}
    for name in ("timeseries.npz", "trajectories.png", "barrier.png", "formation_error.png"):
        assert (out / name).stat().st_size > 0


@pytest.mark.timeout(60)
def test_design_prints_checks():
    proc = swarm("design", str(RING))
    assert proc.returncode == 0
    assert "Theta =" in proc.stdout and "[ok  ] eq. (P b)" in proc.stdout
    assert "theta_2* (true plant)" in proc.stdout


@pytest.mark.timeout(60)
def test_bad_input_exits_2_with_the_key():
    proc = swarm("sim", str(RING), "--set", "filter.alpha0=-3")
    assert proc.returncode == 2
    assert "filter.alpha0: Input should be greater than 0" in proc.stderr
    proc = swarm("design", str(RING), "--set", "reference.Q0=4.0")
    assert proc.returncode == 2
    assert "R of A_m^T R" in proc.stderr


@pytest.mark.timeout(150)
def test_bench_control_json(tmp_path: Path):
    short = tmp_path / "short.toml"
    short.write_text(RING.read_text().replace("duration = 20.0", "duration = 1.0"))
    proc = swarm("bench", "control", "--json", "--scenario", str(short))
    assert proc.returncode == 0, proc.stderr
    fig = json.loads(proc.stdout.strip().splitlines()[-1])
    assert set(fig) == {"control_step_us", "piqp_solve_us", "sim_wall_s", "sim_time_s"}
    assert fig["control_step_us"]["p50"] > 0 and fig["piqp_solve_us"]["p99"] >= fig["piqp_solve_us"]["p50"]
    assert fig["sim_time_s"] == pytest.approx(1.0)


@pytest.mark.timeout(200)
def test_bench_net_json_is_one_line_with_every_figure():
    proc = swarm("bench", "net", "--json", "--sizes", "4", "--duration", "3", "--repeat", "2", timeout=180)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1
    fig = json.loads(lines[0])
    assert set(fig) == {"chain_latency_ms", "zenoh_rtt_ms", "scale", "machine"}
    assert set(fig["scale"]) == {"4"}
    row = fig["scale"]["4"]
    assert set(row) == {"missed_pct", "cpu_pct_per_agent", "rss_mb_per_agent", "msgs_per_s", "edges", "runs",
                        "safety_radius_m", "unsafe_runs"}
    assert len(row["runs"]) == 2 and row["unsafe_runs"] == 0
    for key in ("missed_pct", "cpu_pct_per_agent", "msgs_per_s"):  # the median of two runs lies between them
        assert min(run[key] for run in row["runs"]) <= row[key] <= max(run[key] for run in row["runs"])
    chain = fig["chain_latency_ms"]
    assert chain["p99"] >= chain["p50"] > 0 and len(chain["runs"]) == 2
    for probe in fig["machine"].values():
        assert probe["compute_ms"] > 0 and probe["memory_read_ns"] > 0
        assert probe["wake_rtt_us"]["p99"] >= probe["wake_rtt_us"]["p50"] > 0


@pytest.mark.timeout(30)
def test_bench_net_refuses_zero_repeats():
    proc = swarm("bench", "net", "--repeat", "0", timeout=20)
    assert proc.returncode == 2 and "--repeat: must be at least 1, not 0" in proc.stderr


@pytest.mark.timeout(60)
def test_report_of_a_recording_it_cannot_read_exits_2_naming_why(tmp_path: Path):
    (tmp_path / "scenario.json").write_text(load_scenario(RING).model_dump_json())
    old = msgpack.packb({"v": 2, "kind": "state", "id": 1, "k": 0, "t": 0.0})  # a schema-2 map
    other_n = encode_state(StateMsg(1, 0, 0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(16), 0))
    stats = encode_stats(StatsMsg(1, {"ticks": 1}))  # readable: not enough for a report
    path = tmp_path / "recording.mcap"
    write_recording(path, [(0.0, "swarm/s/agent/1/stats", stats)] * 50)
    whole = path.read_bytes()
    cases = [([(0.0, "swarm/s/agent/1/state", old)], "none of its agents' state messages could be read "
                                                     "({'not_a_record': 1})"),
             ([(0.0, "swarm/s/agent/1/state", other_n), (0.1, "swarm/s/agent/1/stats", stats)], "({'bad_n': 1})"),
             (b"a msgpack stream, not MCAP", "not an MCAP recording (InvalidMagic at byte 8)"),
             (whole[:40] + bytes(200) + whole[240:], "not an MCAP recording")]  # a chunk that is not one
    for data, expected in cases:
        if isinstance(data, bytes):
            path.write_bytes(data)
        else:
            write_recording(path, data)
        proc = swarm("report", str(tmp_path))
        assert proc.returncode == 2 and expected in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr


@pytest.mark.timeout(60)
def test_version_and_a_wrong_path_get_a_line_not_a_traceback(tmp_path: Path):
    proc = swarm("--version")
    assert proc.returncode == 0 and proc.stdout.startswith("zenoh-swarm ")
    for args, says in ((("report", str(tmp_path / "missing")), "no such directory"),
                       (("report", str(tmp_path)), "not the directory of a swarm run (no scenario.json)"),
                       (("sim", str(tmp_path)), "a directory, not a scenario file")):
        proc = swarm(*args)
        assert proc.returncode == 2 and says in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.timeout(60)
def test_monitor_against_a_dead_endpoint_says_so_and_fails():
    import socket

    from swarm.runtime.ports import free_port

    endpoint = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    proc = swarm("monitor", "--swarm", "nobody", "--connect", endpoint, "--seconds", "5", timeout=40)
    assert proc.returncode == 1, proc.stderr
    assert f"reached no router or peer at {endpoint}" in proc.stderr and "agents" not in proc.stdout
    proc = swarm("monitor", "--swarm", "nobody", "--connect", endpoint, "--foxglove", timeout=40)
    assert proc.returncode == 2 and "--foxglove needs --scenario" in proc.stderr, proc.stderr


@pytest.mark.timeout(150)
def test_compare_says_what_it_flies_and_prints_a_row_per_law(tmp_path: Path):
    short = tmp_path / "short.toml"
    short.write_text(f'extends = "{(SCENARIOS / "rates" / "ring_50hz.toml").resolve()}"\nname = "short"\n\n'
                     '[simulation]\nduration = 1.0\n')
    done = swarm("compare", str(short))
    assert done.returncode == 0, done.stderr
    assert [line.split(":")[0] for line in done.stderr.splitlines()] == ["[1/2] short, paper law", "[1/2] short, paper law",
                                                                         "[2/2] short, default law", "[2/2] short, default law"]
    assert "done in" in done.stderr.splitlines()[1]
    rows = [line for line in done.stdout.splitlines() if line.startswith("| short |")]
    assert [row.split("|")[2].strip() for row in rows] == ["paper", "default"]
