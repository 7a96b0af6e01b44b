"""``swarm bench net``: the telemetry-to-command chain vs a bare Zenoh round trip, and scaling in N.

Three figures, all on loopback:

- the chain latency of a networked wall-clock run: the plant sends a vehicle's telemetry report
  and receives that vehicle's setpoint for the same tick (plant -> MAVLink -> gateway -> Zenoh ->
  agent -> Zenoh -> gateway -> MAVLink -> plant);
- its baseline, a bare Zenoh ping-pong between two processes, each a peer of one router, as every
  swarm node is;
- scaling: N agents (ring plus chords, about 1.5 N edges) at 50 Hz for N in ``sizes``, with the
  share of missed control ticks, CPU and memory per agent process and the state-message rate.

Each size runs ``repeat`` times and every figure is the median of its runs, each run's own kept
beside it. Beside them, the machine's speed before and after (:mod:`swarm.bench.machine`): on a shared VM
the same code's figures follow it.
"""

from __future__ import annotations

import json
import math
import os
import queue
import select
import socket
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from sim_plant.truth import TRUTH_FILE, read_truth
from swarm.bench.machine import compute_cpu_ms, machine_speed
from swarm.runtime.launcher import run_swarm
from swarm.runtime.overload import missed_pct
from swarm.runtime.ports import free_port
from swarm.runtime.session import open_session, router_config, session_config
from swarm.scenario import load_scenario, parse_scenario

TEMPLATE = Path(__file__).resolve().parents[2] / "deploy" / "scenarios" / "rates" / "ring_50hz.toml"
PING_KEY = "bench/ping"
PONG_KEY = "bench/pong"
PAYLOAD_BYTES = 280  # about one encoded state message (n = m = 2)
WARMUP = 200
REPLY_TIMEOUT_S = 10.0  # a ping this long unanswered is a failure, not a slow sample
START_TIMEOUT_S = 120.0  # for the echo child to say it is subscribed (imports take seconds on a loaded host)
ROUTE_TIMEOUT_S = 60.0  # then for its first pong
CHILD_EXIT_S = 5.0
SPACING_M = 3.0
SHIFT_M = (4.0, 3.0)
SPEED_LIMIT_MPS = 10.0
RATE_HZ = 50.0
STEADY_MARGIN_S = 1.0
INTERRUPTED = 130
SCALE_KEYS = ("missed_pct", "cpu_pct_per_agent", "rss_mb_per_agent", "msgs_per_s", "edges")
RUN_KEYS = ("chain_latency_ms", "compute_ms", "min_distance_m", "plant_lateness_ms")  # listed for each run, not as medians


def _percentiles_ms(samples_s: list[float]) -> dict[str, float]:
    arr = np.asarray(samples_s, dtype=float) * 1e3
    return {"p50": float(np.percentile(arr, 50)), "p99": float(np.percentile(arr, 99))}


# ---- bare Zenoh round trip ------------------------------------------------------------------

def echo(router: str) -> None:
    """Child side of :func:`zenoh_rtt`: put every sample of ``bench/ping`` on ``bench/pong``.

    Prints ``ready`` once subscribed; runs until its standard input closes (the parent is done or gone).

    Parameters
    ----------
    router : str
        Zenoh endpoint of the router, e.g. ``tcp/127.0.0.1:7447``.
    """
    with open_session(session_config("peer", [router])) as session:
        pong = session.declare_publisher(PONG_KEY)
        ping = session.declare_subscriber(PING_KEY, lambda sample: pong.put(bytes(sample.payload)))
        print("ready", flush=True)
        sys.stdin.read()
        ping.undeclare()
        pong.undeclare()


def _start_echo(router: str) -> subprocess.Popen:
    code = "import sys; from swarm.bench.net import echo; echo(sys.argv[1])"
    return subprocess.Popen([sys.executable, "-c", code, router], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _stop_echo(proc: subprocess.Popen) -> str:
    """Close the child's input, kill it if it does not exit; returns its standard error."""
    try:
        _, err = proc.communicate(timeout=CHILD_EXIT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate(timeout=CHILD_EXIT_S)
    return err.decode(errors="replace")


def _ping(pub: zenoh.Publisher, pongs: queue.SimpleQueue, seq: int, timeout: float) -> float | None:
    """One round trip (s), or None when no matching pong came within ``timeout`` (s)."""
    payload = seq.to_bytes(8, "little") + bytes(PAYLOAD_BYTES - 8)
    t0 = time.perf_counter()
    pub.put(payload)
    deadline = t0 + timeout
    while (left := deadline - time.perf_counter()) > 0:
        try:
            reply = pongs.get(timeout=left)
        except queue.Empty:
            return None
        if reply[:8] == payload[:8]:
            return time.perf_counter() - t0
    return None


def _wait_for_route(pub: zenoh.Publisher, pongs: queue.SimpleQueue, proc: subprocess.Popen) -> int:
    """Wait for the child's ``ready`` line, then ping until the first pong (it is routed); returns
    the next sequence number. Both waits are generous: on a loaded host the child's start takes
    seconds, and only a child that never comes up is an error."""
    ready, _, _ = select.select([proc.stdout], [], [], START_TIMEOUT_S)
    if not ready or proc.stdout.readline().strip() != b"ready":
        raise RuntimeError(f"the echo process did not start within {START_TIMEOUT_S:.0f} s (exit status {proc.poll()})")
    deadline = time.monotonic() + ROUTE_TIMEOUT_S
    seq = 0
    while time.monotonic() < deadline and proc.poll() is None:
        seq += 1
        if _ping(pub, pongs, seq, 0.1) is not None:
            return seq + 1
    raise RuntimeError(f"no pong within {ROUTE_TIMEOUT_S:.0f} s of the echo's start (exit status {proc.poll()})")


def zenoh_rtt(samples: int = 2000) -> dict[str, float]:
    """Round-trip time of a bare Zenoh put / subscribe / put back between two processes.

    An in-process router on a free loopback port, this process and an echo child as its peers,
    payloads the size of a state message, one ping in flight at a time after a warm-up.

    Parameters
    ----------
    samples : int
        Round trips measured.

    Returns
    -------
    dict
        ``{"p50": ms, "p99": ms}``.

    Raises
    ------
    RuntimeError
        The echo never answered, or a ping went unanswered for ``REPLY_TIMEOUT_S``.
    """
    router = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    pongs: queue.SimpleQueue[bytes] = queue.SimpleQueue()
    with open_session(router_config([router])), open_session(session_config("peer", [router])) as session:
        pub = session.declare_publisher(PING_KEY)
        sub = session.declare_subscriber(PONG_KEY, lambda sample: pongs.put(bytes(sample.payload)))
        proc = _start_echo(router)
        try:
            seq = _wait_for_route(pub, pongs, proc)
            rtts = []
            for k in range(WARMUP + samples):
                rtt = _ping(pub, pongs, seq + k, REPLY_TIMEOUT_S)
                if rtt is None:
                    raise RuntimeError(f"ping {k} unanswered for {REPLY_TIMEOUT_S:.0f} s")
                if k >= WARMUP:
                    rtts.append(rtt)
        finally:
            err = _stop_echo(proc)
            sub.undeclare()
            pub.undeclare()
    if proc.returncode != 0:
        raise RuntimeError(f"echo process exited with status {proc.returncode}: {err[-500:]}")
    return _percentiles_ms(rtts)


# ---- scenarios of N agents ------------------------------------------------------------------

def ring_with_chords(ids: list[int]) -> list[list[int]]:
    """Ring over ``ids`` plus a chord from each of the first half to its opposite, without duplicates.

    About 1.5 N edges for N agents (exactly 1.5 N for even N >= 4).
    """
    n = len(ids)
    pairs = [(a, (a + 1) % n) for a in range(n)] + [(a, a + n // 2) for a in range(n // 2)]
    unique = list(dict.fromkeys(tuple(sorted((ids[a], ids[b]))) for a, b in pairs if a != b))
    return [list(e) for e in unique]


def _grid(n_agents: int) -> np.ndarray:
    """``n_agents`` points of a square grid ``SPACING_M`` apart, centred on the origin (m), shape (N, 2)."""
    cols = math.ceil(math.sqrt(n_agents))
    rows = math.ceil(n_agents / cols)
    a = np.arange(n_agents)
    return SPACING_M * np.stack([a % cols - (cols - 1) / 2.0, a // cols - (rows - 1) / 2.0], axis=1)


def scale_scenario(n_agents: int, duration: float = 10.0) -> dict[str, Any]:
    """ring_50hz with ``n_agents`` agents: the scenario document (validated) of one scaling run.

    Agents start on a square grid ``SPACING_M`` apart and fly to the same grid shifted by
    ``SHIFT_M``, both centred on the origin; graph :func:`ring_with_chords`; no obstacles; the
    template's controller, rate (``RATE_HZ``) and inter-agent barrier (sensing through the gateway).
    The template's plant is open-loop unstable: its drift grows with the distance from the origin,
    and at the template's 5 m/s the outer agents of a large grid cannot overcome it, so the speed
    limit is ``SPEED_LIMIT_MPS`` and the inter-agent margin grows with it (tube + v_max T).

    Parameters
    ----------
    n_agents : int
        Number of agents (>= 2).
    duration : float
        Flight time (s).
    """
    if n_agents < 2:
        raise ValueError("a swarm benchmark needs at least 2 agents")
    doc = tomllib.loads(TEMPLATE.read_text())
    ids = list(range(1, n_agents + 1))
    grid = _grid(n_agents)
    shift = np.asarray(SHIFT_M) / 2.0
    doc["name"] = f"bench/net_n{n_agents}"
    doc["description"] = f"{n_agents} agents, ring plus chords, 50 Hz, no obstacles"
    doc["agents"] = [{"id": i, "x0": [float(v) for v in p - shift], "target": [float(v) for v in p + shift]}
                     for i, p in zip(ids, grid)]
    doc["graph"] = {"edges": ring_with_chords(ids)}
    doc["obstacles"] = []
    doc["simulation"] = {**doc["simulation"], "duration": float(duration), "control_rate": RATE_HZ}
    doc["limits"] = {**doc["limits"], "speed": SPEED_LIMIT_MPS}
    doc["interagent"] = {**doc["interagent"], "margin": doc["filter"]["tube"] + SPEED_LIMIT_MPS / RATE_HZ}
    parse_scenario(doc, doc["name"])
    return doc


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML form for {type(value).__name__}")


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def to_toml(doc: dict[str, Any]) -> str:
    """TOML text of a scenario document: top-level tables and arrays of tables, nested tables inline."""
    plain = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict) and not _is_table_array(v)]
    blocks = ["\n".join(plain)]
    for key, value in doc.items():
        if isinstance(value, dict):
            blocks.append("\n".join([f"[{key}]", *(f"{k} = {_toml_value(v)}" for k, v in value.items())]))
        elif _is_table_array(value):
            blocks.extend("\n".join([f"[[{key}]]", *(f"{k} = {_toml_value(v)}" for k, v in item.items())])
                          for item in value)
    return "\n\n".join(blocks) + "\n"


# ---- CPU and memory of the child processes --------------------------------------------------

def _cpu_s(pid: int) -> float:
    """utime + stime of a process (s), from /proc/<pid>/stat."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _rss_kb(pid: int) -> int:
    """Resident set size of a process (kB), 0 once it has exited."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


@dataclass
class RunSampler:
    """``every_second`` callback of :func:`run_swarm`: CPU time and peak memory of every child
    process, and the machine's compute probe on the CPU clock (:func:`compute_cpu_ms`)."""

    cpu: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    rss_kb: dict[str, int] = field(default_factory=dict)
    compute: list[tuple[float, float]] = field(default_factory=list)

    def __call__(self, pids: dict[str, int]) -> None:
        now = time.monotonic()
        for name, pid in pids.items():
            try:
                cpu, rss = _cpu_s(pid), _rss_kb(pid)
            except (FileNotFoundError, ProcessLookupError):
                continue
            self.cpu.setdefault(name, []).append((now, cpu))
            self.rss_kb[name] = max(self.rss_kb.get(name, 0), rss)
        self.compute.append((now, compute_cpu_ms()))

    def cpu_pct(self, prefix: str, window_s: float) -> float:
        """Mean CPU use (% of one core) of the children named ``prefix...`` over the last ``window_s`` seconds.

        Start-up (imports, sessions, waiting for the others) comes before that window when it is
        the run's flight time less a margin.
        """
        shares = []
        for name, readings in self.cpu.items():
            if not name.startswith(prefix):
                continue
            end_t, end_cpu = readings[-1]
            start_t, start_cpu = next((t, c) for t, c in readings if t >= end_t - window_s)
            if end_t > start_t:
                shares.append(100.0 * (end_cpu - start_cpu) / (end_t - start_t))
        if not shares:
            raise RuntimeError(f"fewer than two CPU samples of {prefix!r}: the run was too short to measure")
        return float(np.mean(shares))

    def compute_ms(self, window_s: float) -> float:
        """Median of the compute probe (ms of CPU, :func:`compute_cpu_ms`) over the last ``window_s`` seconds."""
        if not self.compute:
            raise RuntimeError("no compute probe was taken: the run was too short to measure")
        end_t = self.compute[-1][0]
        return float(np.median([ms for t, ms in self.compute if t >= end_t - max(window_s, 0.0)]))

    def rss_mb(self, prefix: str) -> float:
        """Mean over the children named ``prefix...`` of each one's peak resident memory (MB)."""
        return float(np.mean([kb for name, kb in self.rss_kb.items() if name.startswith(prefix)])) / 1024.0


# ---- runs -----------------------------------------------------------------------------------

def _failure(run_dir: Path, most: int = 3) -> str:
    """The error lines (``swarm <node>: ...``) the run's processes logged, the first ``most`` of them."""
    lines = [line for log in sorted((run_dir / "logs").glob("*.log"))
             for line in log.read_text(errors="replace").splitlines() if line.startswith("swarm ")]
    return "; ".join(lines[:most]) or f"see {run_dir / 'logs'}"


def scale_run(n_agents: int, duration: float, workdir: Path) -> dict[str, Any]:
    """One wall-clock networked run of :func:`scale_scenario` in ``workdir/n<N>``.

    Parameters
    ----------
    n_agents : int
        Number of agents.
    duration : float
        Flight time (s); at least 3 s, so that CPU is sampled after start-up.
    workdir : Path
        Parent of the run directory.

    Returns
    -------
    dict
        ``missed_pct`` (% of control ticks missed), ``cpu_pct_per_agent`` (% of one core),
        ``rss_mb_per_agent`` (peak, MB), ``msgs_per_s`` (state messages received by all agents
        per second), ``edges``, ``gateway_cpu_pct`` (% of one core), ``chain_latency_ms``
        (``{"p50", "p99"}``, ms), ``compute_ms`` (the machine's compute probe during the flight,
        median, ms of CPU), ``min_distance_m`` (the closest two vehicles came, by the plant's own
        monitor, m; None when it saw no pair), ``safety_radius_m`` and ``plant_lateness_ms`` (how late
        the plant's reports went out: :func:`sim_plant.server.lateness_summary`).

    Raises
    ------
    RuntimeError
        The run did not complete; the message holds the errors its processes logged.
    KeyboardInterrupt
        The run was interrupted (Ctrl-C or SIGTERM).
    """
    if duration < 3.0:
        raise ValueError("duration must be at least 3 s")
    run_dir = workdir / f"n{n_agents}"
    run_dir.mkdir(parents=True, exist_ok=True)
    doc = scale_scenario(n_agents, duration)
    path = run_dir / "scenario.toml"
    path.write_text(to_toml(doc))
    sampler = RunSampler()
    status = run_swarm(load_scenario(path), path, [], run_dir, "wallclock", quiet=True, every_second=sampler, record=False)
    if status == INTERRUPTED:
        raise KeyboardInterrupt
    if status != 0:
        raise RuntimeError(f"N = {n_agents}: the run exited with status {status}: {_failure(run_dir)}")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    plant = read_truth(run_dir)
    if plant is None:
        raise RuntimeError(f"N = {n_agents}: the plant wrote no {TRUTH_FILE}: {_failure(run_dir)}")
    received = sum(sum(by_source.values()) for by_source in metrics["messages_received"].values())
    window = plant["final_t"] - STEADY_MARGIN_S
    return {
        "missed_pct": missed_pct(metrics),
        "cpu_pct_per_agent": sampler.cpu_pct("agent ", window),
        "rss_mb_per_agent": sampler.rss_mb("agent "),
        "gateway_cpu_pct": sampler.cpu_pct("gateway", window),
        "msgs_per_s": received / plant["final_t"],
        "edges": len(doc["graph"]["edges"]),
        "chain_latency_ms": _percentiles_ms([v / 1e3 for v in plant["chain_latency_ms"]]),
        "compute_ms": sampler.compute_ms(window),
        "min_distance_m": plant["min_distance"],  # None when the plant saw no pair
        "safety_radius_m": doc["interagent"]["safety_radius"],
        "plant_lateness_ms": plant["report_lateness_ms"],
    }


def median_of_runs(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """One size's figures over its repeated runs: the median of each, and every run's own under ``runs``.

    Failed runs (``{"error": ...}``) are listed but left out of the medians; when every run
    failed, the result is ``{"error": ...}`` with their messages.
    """
    ok = [run for run in runs if "error" not in run]
    if not ok:
        return {"error": "; ".join(run["error"] for run in runs)}
    row: dict[str, Any] = {k: float(np.median([run[k] for run in ok])) for k in SCALE_KEYS if k != "edges"}
    row["edges"] = ok[0]["edges"]
    row["safety_radius_m"] = ok[0]["safety_radius_m"]
    row["unsafe_runs"] = sum(run["min_distance_m"] is not None and run["min_distance_m"] < run["safety_radius_m"] for run in ok)
    row["runs"] = [run if "error" in run else {k: run[k] for k in (*SCALE_KEYS, *RUN_KEYS) if k != "edges"}
                   for run in runs]
    return row


def median_chain(row: dict[str, Any]) -> dict[str, Any]:
    """Chain latency of a size: the median over its runs of each run's p50 and p99, and every run's."""
    chains = [run["chain_latency_ms"] for run in row["runs"] if "error" not in run]
    return {"p50": float(np.median([c["p50"] for c in chains])), "p99": float(np.median([c["p99"] for c in chains])),
            "runs": chains}


def bench_net(sizes: tuple[int, ...] = (4, 16, 32, 64), duration: float = 10.0, repeat: int = 3,
              workdir: Path | None = None) -> dict[str, Any]:
    """Every figure: the machine's speed and the Zenoh round-trip baseline first (idle machine),
    then ``repeat`` rounds of one run per size, then the machine's speed again.

    A shared machine's speed drifts within minutes, so each size runs ``repeat`` times, in rounds
    (every size once, then again), and each figure is the median over its runs; the runs' own
    figures are kept beside it.

    Parameters
    ----------
    sizes : tuple of int
        Swarm sizes N; the chain latency is the one of the smallest.
    duration : float
        Flight time of each run (s).
    repeat : int
        Runs per size (at least 1).
    workdir : Path, optional
        Where the run directories go; default a temporary directory, removed afterwards.

    Returns
    -------
    dict
        ``{"chain_latency_ms": {"p50", "p99", "runs"}, "zenoh_rtt_ms": {"p50", "p99"},
        "scale": {"<N>": {missed_pct, cpu_pct_per_agent, rss_mb_per_agent, msgs_per_s, edges,
        safety_radius_m, unsafe_runs, runs}}, "machine": {"before": ..., "after": ...}}``
        (:func:`swarm.bench.machine.machine_speed`); each run in ``runs`` has its own figures,
        chain latency, compute probe and closest pair (:func:`scale_run`); ``unsafe_runs`` counts
        the runs whose closest pair came nearer than the safety radius. A size whose every run
        failed gets ``{"error": message}`` instead, and the chain latency is None when every size
        failed.
    """
    if repeat < 1:
        raise ValueError("repeat must be at least 1")
    before = machine_speed()
    rtt = zenoh_rtt()
    runs: dict[int, list[dict[str, Any]]] = {n: [] for n in sorted(sizes)}
    with tempfile.TemporaryDirectory(prefix="bench-net-") as tmp:
        root = workdir or Path(tmp)
        for _ in range(repeat):
            for n, done in runs.items():
                try:
                    done.append(scale_run(n, duration, root))
                except RuntimeError as err:
                    done.append({"error": str(err)})
    after = machine_speed()
    scale = {n: median_of_runs(done) for n, done in runs.items()}
    ok = [n for n, row in scale.items() if "error" not in row]
    return {
        "chain_latency_ms": median_chain(scale[min(ok)]) if ok else None,
        "zenoh_rtt_ms": rtt,
        "scale": {str(n): row for n, row in scale.items()},
        "machine": {"before": before, "after": after},
    }


def format_report(fig: dict[str, Any]) -> str:
    """Human-readable table of :func:`bench_net`'s figures."""
    chain, rtt = fig["chain_latency_ms"], fig["zenoh_rtt_ms"]
    lines = [f"{'':46s}{'p50 (ms)':>10s}{'p99 (ms)':>10s}"]
    if chain is not None:
        lines.append(f"{'chain: telemetry out -> setpoint back':46s}{chain['p50']:10.3f}{chain['p99']:10.3f}")
    lines += [f"{'baseline: bare Zenoh round trip, 2 processes':46s}{rtt['p50']:10.3f}{rtt['p99']:10.3f}",
              "",
              (f"{'N':>4s}{'edges':>7s}{'msgs/s':>10s}{'msgs/s/edge':>13s}{'missed %':>10s}"
               f"{'CPU %/agent':>13s}{'RSS MB/agent':>14s}")]
    for n, row in fig["scale"].items():
        if "error" in row:
            lines.append(f"{n:>4s}  failed: {row['error']}")
            continue
        lines.append(f"{n:>4s}{row['edges']:7d}{row['msgs_per_s']:10.0f}{row['msgs_per_s'] / row['edges']:13.1f}"
                     f"{row['missed_pct']:10.2f}{row['cpu_pct_per_agent']:13.1f}{row['rss_mb_per_agent']:14.1f}")
    lines += ["", "each run (the figures above are their medians):"]
    if chain is not None:
        lines.append("  chain p99 " + " / ".join(f"{run['p99']:.2f}" for run in chain["runs"]) + " ms")
    for n, row in fig["scale"].items():
        if "error" in row:
            continue
        each = [run for run in row["runs"] if "error" not in run]
        failed = len(row["runs"]) - len(each)
        missed = " / ".join(f"{run['missed_pct']:.2f}" for run in each)
        probe = " / ".join(f"{run['compute_ms']:.0f}" for run in each)
        closest = " / ".join("-" if run["min_distance_m"] is None else f"{run['min_distance_m']:.2f}" for run in each)
        late = " / ".join(f"{run['plant_lateness_ms']['p99']:.1f}" for run in each)
        behind = sum(run["plant_lateness_ms"]["behind"] for run in each)
        lines.append(f"  N = {n}: missed {missed} %, compute probe during the run {probe} ms, closest pair {closest} m"
                     f" (safety radius {row['safety_radius_m']:.2f} m, {row['unsafe_runs']} unsafe), plant reports late"
                     f" p99 {late} ms ({behind} more than a period)" + (f", {failed} failed" if failed else ""))
    lines.append("")
    for when, probe in fig["machine"].items():
        lines.append(f"machine {when:6s}: compute probe {probe['compute_ms']:.1f} ms, memory read {probe['memory_read_ns']:.1f} ns, "
                     f"wake-up round trip p50 {probe['wake_rtt_us']['p50']:.0f} us p99 {probe['wake_rtt_us']['p99']:.0f} us")
    return "\n".join(lines)
