"""The ``swarm`` command."""

from __future__ import annotations

import argparse
import json
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np

from swarm.control.design import DesignError
from swarm.control.matching import MatchingError
from swarm.runtime.topology import MODES, PEER_MESH_MAX_AGENTS
from swarm.recording import RecordingError
from swarm.scenario import ScenarioError, load_scenario


RUN_DESCRIPTION = """\
The networked run: a Zenoh router, the vehicles, the MAVLink gateway and one OS process per agent.

What flies is the scenario's [vehicles] table (docs/vehicles.md):
  backend = "plant"            the bundled plant (the paper's, no flight modes; lockstep or wall clock),
                               or with autopilot = "ardupilot" / "px4" behind emulated autopilots
  backend = "ardupilot-sitl"   one ArduCopter SITL per vehicle, started here (ARDUCOPTER = the binary,
                               with copter.parm beside it; or vehicles.binary)
  backend = "px4-sitl"         one PX4 SITL (SIH) per vehicle, started here (PX4_SITL = the folder with
                               bin/px4 and etc/, e.g. PX4's build/px4_sitl_default)
  backend = "mavlink"          your own vehicles, real or SITL: agents[k].vehicle.link is a pymavlink
                               connection string (tcp:HOST:PORT, udpin:HOST:PORT, /dev/ttyUSB0,57600)
Flown vehicles connect, wait for their estimator, enter GUIDED / OFFBOARD, arm, take off to their
altitude, fly the formation once all are airborne and land at the end or on Ctrl-C.

  swarm run deploy/scenarios/sitl/copter_4.toml       4 ArduCopter SITL, scenario to landing
  swarm run deploy/scenarios/sitl/px4_4.toml          4 PX4 SITL
"""


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key by its dotted TOML path (repeatable), e.g. --set filter.alpha0=10")


def _cmd_sim(args: argparse.Namespace) -> int:
    from swarm.assembly import assemble
    from swarm.authority_check import authority_warnings
    from swarm.fault_spec import LINK_KINDS, describe
    from swarm.progress import Progress
    from swarm.sim.run import run_simulation

    scenario = load_scenario(args.scenario, args.overrides)
    asm = assemble(scenario.as_paper_law() if args.paper_law else scenario)
    for line in authority_warnings(asm):
        print(f"swarm sim: WARNING: {line}", file=sys.stderr)
    out = args.out or Path("runs") / asm.scenario.name.replace("/", "_")

    bar = Progress()

    def progress(t: float, x: np.ndarray, min_h: np.ndarray) -> None:
        err = float(np.linalg.norm(x - asm.targets, axis=-1).max())
        h = asm.barriers.value(x)
        clearance = ""
        if h.size:  # the agent nearest an obstacle now, and the lowest h of the run so far (every plant step)
            nearest = int(np.argmin(h.min(axis=-1)))
            clearance = f"   min h {float(h.min()):8.4f} (agent {asm.ids[nearest]}), lowest so far {float(min_h.min()):.4f}"
        bar.show(f"  t = {t:6.1f} s   formation error {err:8.4f} m{clearance}")

    if not args.quiet:
        print(f"simulating {asm.scenario.name} ({len(asm.ids)} agents, law {asm.scenario.controller.law}, "
              f"{asm.scenario.simulation.duration:g} s)")
    unsimulated = [describe(f) for f in scenario.faults if f.kind not in LINK_KINDS]
    if unsimulated:
        print(f"swarm sim: flying without the faults that act on processes and vehicles ({'; '.join(unsimulated)}): "
              f"swarm run applies them", file=sys.stderr)
    metrics = run_simulation(asm, out, None if args.quiet else progress, plots=not args.no_plots, mcap=args.mcap)
    bar.end()
    keys = ("safe", "converged", "stalled", "min_h", "collided_agents", "final_formation_error", "settled_formation_error",
            "final_equilibrium_error", "settle_time_5pct", "min_interagent_distance", "max_command_speed", "qp_solves", "qp_infeasible",
            "diverged", "wall_time_s")
    print(json.dumps({k: metrics[k] for k in keys}, indent=2))
    print(f"wrote {out}/metrics.json, timeseries.npz" + (", recording.mcap" if args.mcap else "")
          + ("" if args.no_plots else ", trajectories.png, barrier.png, formation_error.png"))
    return 0


def _cmd_design(args: argparse.Namespace) -> int:
    from swarm.assembly import assemble, build_design
    from swarm.authority_check import authority_warnings
    from swarm.control.matching import matching_parameters

    s = load_scenario(args.scenario, args.overrides)
    design = build_design(s)
    print(design.report())
    n, m, p = s.n, s.m, s.p
    est = matching_parameters(design, s.matrix(s.estimate.A, n, n), s.matrix(s.estimate.Lambda, m, m), s.matrix(s.estimate.Xi, m, p))
    true = matching_parameters(design, s.matrix(s.plant.A, n, n), s.matrix(s.plant.Lambda, m, m), s.matrix(s.plant.Xi, m, p))
    names = ["theta_1", "theta_2", "theta_3", "theta_4"]
    for name, t0, ts in zip(names, est.blocks, true.blocks):
        print(f"{name}(0) =\n{np.array2string(t0, precision=4)}\n{name}* (true plant) =\n{np.array2string(ts, precision=4)}")
    asm = assemble(s)
    radius = asm.authority_radius
    why_none = "no speed limit" if s.limits.speed is None else "no drift the speed limit must beat"
    print("authority radius: " + (f"none ({why_none})" if radius is None else
                                  f"{radius:.2f} m (docs/crowds.md): starts, targets and obstacle transits within it"))
    for line in authority_warnings(asm):
        print(f"WARNING: {line}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from swarm.bench.control import DEFAULT_SCENARIO, bench_control, format_report

    fig = bench_control(args.scenario or DEFAULT_SCENARIO)
    if args.json:
        keys = ("control_step_us", "piqp_solve_us", "sim_wall_s", "sim_time_s")
        print(json.dumps({k: fig[k] for k in keys}))
    else:
        print(format_report(fig))
    return 0


def _sizes(text: str) -> tuple[int, ...]:
    return tuple(int(v) for v in text.split(","))


def _at_least_one(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


def _megabytes(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a size in MB, not {text!r}") from None
    if not value >= 1.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be at least 1 MB, not {text}")
    return value


def _cmd_bench_net(args: argparse.Namespace) -> int:
    from swarm.bench.net import bench_net, format_report

    fig = bench_net(args.sizes, args.duration, args.repeat)
    print(json.dumps(fig) if args.json else format_report(fig))
    return 0 if all("error" not in row for row in fig["scale"].values()) else 1


def _cmd_bench_soak(args: argparse.Namespace) -> int:
    from swarm.bench.soak import bench_soak, format_report

    fig = bench_soak(args.minutes, args.every, args.recording_cap, args.out)
    print(json.dumps(fig) if args.json else format_report(fig))
    return 0 if fig["status"] == 0 else 1


def _cmd_bench_faults(args: argparse.Namespace) -> int:
    from swarm.bench.faults import bench_faults, format_report

    fig = bench_faults(args.out)
    print(json.dumps(fig) if args.json else format_report(fig))
    return 0 if all(row["status"] == 0 for row in fig["rows"]) else 1


def _cmd_bench_crowds(args: argparse.Namespace) -> int:
    from swarm.bench.crowds import bench_crowds, format_report

    fig = bench_crowds(args.seed, args.count, args.sizes, args.workers, args.laws)
    print(json.dumps(fig) if args.json else format_report(fig))
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from swarm.sim.compare import compare, markdown_table

    print(markdown_table(compare(args.scenarios, lambda line: print(line, file=sys.stderr, flush=True))))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from swarm.runtime.launcher import run_swarm

    scenario = load_scenario(args.scenario, args.overrides)
    out = args.out or Path("runs") / (scenario.name.replace("/", "_") + "-net")
    return run_swarm(scenario, args.scenario, args.overrides, out, args.clock, args.quiet, session_mode=args.mode,
                     secure=args.secure, recording_cap=int(args.recording_cap * 2**20), foxglove=args.foxglove)


def _cmd_report(args: argparse.Namespace) -> int:
    from swarm.runtime.report import write_report

    metrics = write_report(args.run_dir)
    print(json.dumps({k: metrics[k] for k in ("safe", "min_h", "final_formation_error", "min_interagent_distance")}, indent=2))
    return 0


def _cmd_init(args: argparse.Namespace) -> int:
    from swarm.assembly import assemble
    from swarm.authority_check import authority_warnings
    from swarm.scenario_template import scenario_text

    path: Path = args.file
    if path.exists() and not args.force:
        print(f"swarm init: {path} exists (--force overwrites it)", file=sys.stderr)
        return 2
    try:
        text = scenario_text(path.stem, args.agents)
    except ValueError as err:
        print(f"swarm init: {err}", file=sys.stderr)
        return 2
    draft = path.with_name(f".{path.name}.draft")
    draft.write_text(text)
    try:
        asm = assemble(load_scenario(draft))  # it validates and its design holds, or this says why
    except BaseException:
        draft.unlink()
        raise
    draft.replace(path)
    for line in authority_warnings(asm):
        print(f"swarm init: WARNING: {line}", file=sys.stderr)
    print(f"wrote {path}: {len(asm.ids)} agents, a ring graph, no obstacles yet; next: swarm design {path}, "
          f"swarm sim {path}")
    return 0


def _cmd_scene(args: argparse.Namespace) -> int:
    from swarm.view.render import SceneError, render_scene

    path = args.recording / "recording.mcap" if args.recording.is_dir() else args.recording
    if not path.is_file():
        print(f"swarm scene: {path}: no such recording", file=sys.stderr)
        return 2
    out = args.out or path.with_name("scene.png")
    try:
        t = render_scene(path, out, args.at, args.title or "")
    except (SceneError, RecordingError) as err:
        print(f"swarm scene: {err}", file=sys.stderr)
        return 2
    print(f"wrote {out} (the scene at t = {t:.2f} s)")
    return 0


def _cmd_secure(args: argparse.Namespace) -> int:
    from swarm.assembly import assemble
    from swarm.runtime.secure import write_secure_files

    scenario = load_scenario(args.scenario, args.overrides)
    swarm = args.swarm or scenario.name.replace("/", "_")
    files = write_secure_files(args.out, swarm, assemble(scenario).graph, args.router)
    print(f"wrote {files.router} (the router's: swarm router --config {files.router} --alarms {swarm}) and one "
          f"session config per user in {files.folder} (each only for its own process: --config FILE); swarm {swarm}")
    return 0


def _node(module: str):
    def run(args: argparse.Namespace) -> int:
        import importlib

        return int(importlib.import_module(module).main(args))
    return run


def _add_node_args(p: argparse.ArgumentParser, scenario: bool = True, session: bool = True) -> None:
    from swarm.runtime.session import add_session_args

    if scenario:
        p.add_argument("--scenario", type=Path, required=True, help="scenario TOML file")
        p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
        p.add_argument("--clock", choices=["lockstep", "wallclock"], default="lockstep")
    if session:
        p.add_argument("--swarm", default="default",
                       help="swarm name in every key (swarm/<name>/...): for swarm run, the scenario's name with / "
                            "replaced by _ (it prints it)")
        add_session_args(p)


def _add_foxglove_arg(p: argparse.ArgumentParser) -> None:
    from swarm.view.live import DEFAULT_PORT

    p.add_argument("--foxglove", type=int, nargs="?", const=DEFAULT_PORT, metavar="PORT",
                   help=f"serve the 3-D scene and the agents' series live to Foxglove on ws://127.0.0.1:PORT "
                        f"(default {DEFAULT_PORT}; docs/viewing.md)")


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="swarm", description="Safe and stable formation control for vehicle swarms.")
    parser.add_argument("--version", action="version", version=f"zenoh-swarm {version('zenoh-swarm')}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("sim", help="single-process simulation of a scenario")
    _add_scenario_args(p)
    p.add_argument("--out", type=Path, help="output directory (default runs/<scenario name>)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--paper-law", action="store_true",
                   help="fly the scenario with the paper's law and nothing added (docs/real_rates.md)")
    p.add_argument("--mcap", action="store_true",
                   help="write the flight's view (3-D scene, per-agent series) into recording.mcap, as swarm run does")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_cmd_sim)

    p = sub.add_parser("init", help="write a first scenario to start from: N agents from a block into a polygon")
    p.add_argument("file", type=Path, help="the scenario file to write (its name: the file's stem)")
    p.add_argument("--agents", type=int, default=4, help="how many agents (2 to 16, default 4)")
    p.add_argument("--force", action="store_true", help="overwrite the file if it exists")
    p.set_defaults(func=_cmd_init)

    p = sub.add_parser("design", help="print the gain design of a scenario and every condition checked")
    _add_scenario_args(p)
    p.set_defaults(func=_cmd_design)

    p = sub.add_parser("run", help="networked run: router, vehicles, gateway and one process per agent",
                       formatter_class=argparse.RawDescriptionHelpFormatter, description=RUN_DESCRIPTION)
    _add_scenario_args(p)
    p.add_argument("--out", type=Path, help="output directory (default runs/<scenario name>-net)")
    p.add_argument("--clock", choices=["lockstep", "wallclock"],
                   help="lockstep: simulated time, deterministic, matches swarm sim; wallclock: real time (default: "
                        "lockstep on the paper's bundled plant, wallclock for vehicles flown through an autopilot)")
    p.add_argument("--mode", choices=MODES, default="auto",
                   help="Zenoh mode of gateway and agents: peer (direct links, lowest latency), client (one link "
                        "each, through the router: least work per process); auto: peer up to "
                        f"{PEER_MESH_MAX_AGENTS} agents, client beyond")
    p.add_argument("--recording-cap", type=_megabytes, default=256, metavar="MB",
                   help="the recording's size limit (default 256 MB): beyond it the oldest quarter goes, the run's "
                        "events stay")
    p.add_argument("--secure", action="store_true",
                   help="authenticate every process (its own password, made for the run) and let each do only what "
                        "its role needs on the swarm's keys; the router denies the rest and raises an alarm "
                        "(docs/security.md)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    _add_foxglove_arg(p)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("report", help="re-make metrics.json and plots of a networked run from its recording")
    p.add_argument("run_dir", type=Path)
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("record", help="record a swarm that runs elsewhere until every agent closes, then its report")
    _add_node_args(p)
    p.add_argument("--out", type=Path, required=True, help="run directory (swarm report reads it)")
    p.set_defaults(func=_node("swarm.runtime.record"))

    p = sub.add_parser("agent", help="one agent process (started by swarm run, or by hand / a service unit)")
    _add_node_args(p)
    p.add_argument("--id", type=int, required=True, help="agent id in the scenario")
    p.add_argument("--state-dir", type=Path, help="wall clock: persist the adaptive parameters and reference state "
                                                  "here, and resume from them after a restart")
    p.set_defaults(func=_node("swarm.runtime.agent"))

    p = sub.add_parser("plant", help="the bundled plant as MAVLink vehicles on UDP endpoints")
    _add_node_args(p, session=False)
    p.add_argument("--ports", required=True, help="comma-separated UDP ports on 127.0.0.1, one per vehicle in id order")
    p.add_argument("--out", type=Path, help="directory for plant.json (truth at the end)")
    p.set_defaults(func=_node("sim_plant.main"))

    p = sub.add_parser("gateway", help="Zenoh <-> MAVLink bridge for every vehicle of a scenario")
    _add_node_args(p)
    p.add_argument("--ports", help="the bundled plant: comma-separated UDP ports of the vehicles, in id order")
    p.add_argument("--links", help="vehicles flown through an autopilot: comma-separated pymavlink connection strings "
                                   "in id order (default: the scenario's agents[k].vehicle.link)")
    p.add_argument("--command-age-limit", type=float,
                   help="wall clock: hold a vehicle in position when its last command is older (s; default "
                        "the scenario's vehicles.command_age_limit: 0.5 s for vehicles flown through an autopilot, "
                        "3 control periods for the paper's)")
    p.add_argument("--startup-timeout", type=float, default=170.0, help="wait this long for every agent (s)")
    p.set_defaults(func=_node("gateway.main"))

    p = sub.add_parser("secure", help="credentials and access control of a secured swarm, for a deployment "
                                       "(docs/security.md)")
    _add_scenario_args(p)
    p.add_argument("--router", required=True, metavar="ENDPOINT", help="where the router listens, e.g. tcp/10.0.0.1:7447")
    p.add_argument("--out", type=Path, required=True, help="folder for the files (fresh passwords each time)")
    p.add_argument("--swarm", help="swarm name in every key (default: the scenario's name, as swarm run names it)")
    p.set_defaults(func=_cmd_secure)

    p = sub.add_parser("router", help="a Zenoh router (Python); deploy/zenoh/router.json5 also suits zenohd")
    p.add_argument("--listen", action="append", default=None, metavar="ENDPOINT")
    p.add_argument("--config", type=Path, help="JSON5 router config")
    p.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                   help="another router of the swarm to connect to (repeatable)")
    p.add_argument("--alarms", metavar="SWARM", help="report what access control denies, in the log and on "
                   "swarm/SWARM/alarm (swarm monitor shows it)")
    p.set_defaults(func=_node("swarm.runtime.router"))

    p = sub.add_parser("scene", help="draw the 3-D scene of a recording from above, at one instant, into a PNG")
    p.add_argument("recording", type=Path, help="a recording.mcap, or the run directory that has it")
    p.add_argument("--at", type=float, help="flight time (s; default: the end)")
    p.add_argument("--out", type=Path, help="the PNG (default: scene.png beside the recording)")
    p.add_argument("--title", help="a title above the picture")
    p.set_defaults(func=_cmd_scene)

    p = sub.add_parser("monitor", help="live view of a running swarm from any host that reaches its router")
    _add_node_args(p, scenario=False)
    p.add_argument("--seconds", type=float, help="stop after this long (default: until Ctrl-C)")
    _add_foxglove_arg(p)
    p.add_argument("--scenario", type=Path, help="the scenario flown (with --foxglove: its obstacles, targets, graph)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="an override the run was made with (repeatable)")
    p.set_defaults(func=_node("swarm.runtime.monitor"))

    p = sub.add_parser("fault", help="inject a fault into a running wall-clock swarm run (docs/faults.md)")
    _add_node_args(p, scenario=False)
    p.add_argument("kind", help="link_drop, link_loss, link_delay, agent_kill, agent_freeze, gateway_kill, "
                                "router_restart or vehicle_silent")
    p.add_argument("keys", nargs="*", metavar="KEY=VALUE", help="the fault's keys, as in [[faults]] (no start: it acts now)")
    p.set_defaults(func=_node("swarm.runtime.fault_command"))

    p = sub.add_parser("compare", help="fly scenarios with their own law and with the paper's, print a table")
    p.add_argument("scenarios", type=Path, nargs="+", help="scenario TOML files")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("bench", help="benchmarks")
    bench = p.add_subparsers(dest="target", required=True)
    b = bench.add_parser("control", help="control step vs raw PIQP, and the 20 s simulation")
    b.add_argument("--json", action="store_true", help="print one JSON line")
    b.add_argument("--scenario", type=Path, help="scenario to replay (default: the paper's ring with filter)")
    b.set_defaults(func=_cmd_bench)
    b = bench.add_parser("net", help="telemetry -> command chain vs bare Zenoh round trip, and scaling in N")
    b.add_argument("--json", action="store_true", help="print the figures as one JSON line")
    b.add_argument("--sizes", type=_sizes, default=(4, 16, 32, 64), metavar="N,N,...",
                   help="swarm sizes (default 4,16,32,64)")
    b.add_argument("--duration", type=float, default=10.0, metavar="S", help="flight time of each run (s)")
    b.add_argument("--repeat", type=_at_least_one, default=3, metavar="R",
                   help="runs per size; each figure is their median (default 3)")
    b.set_defaults(func=_cmd_bench_net)
    b = bench.add_parser("soak", help="a long wall-clock run with a fault every so often: recovery, memory, "
                                      "recording size (docs/faults.md)")
    b.add_argument("--minutes", type=float, default=10.0, help="flight time (default 10 min)")
    b.add_argument("--every", type=float, default=30.0, metavar="S", help="seconds between faults (default 30)")
    b.add_argument("--recording-cap", type=_megabytes, default=256, metavar="MB", help="the run's recording cap")
    b.add_argument("--json", action="store_true", help="print the figures as one JSON line")
    b.add_argument("--out", type=Path, help="keep the run here (default: a temporary folder)")
    b.set_defaults(func=_cmd_bench_soak)

    b = bench.add_parser("faults", help="every fault scenario in wall clock: detection, recovery, safety (docs/faults.md)")
    b.add_argument("--json", action="store_true", help="print the figures as one JSON line")
    b.add_argument("--out", type=Path, help="keep the runs here (default: a temporary folder)")
    b.set_defaults(func=_cmd_bench_faults)
    b = bench.add_parser("crowds", help="success rate on random crowd scenarios, beside the plain filter (docs/crowds.md)")
    b.add_argument("--seed", type=int, default=1, help="seed of the generated scenarios (default 1)")
    b.add_argument("--count", type=_at_least_one, default=50, metavar="K", help="scenarios per size (default 50)")
    b.add_argument("--sizes", type=_sizes, default=(4, 8, 12, 16), metavar="N,N,...", help="swarm sizes (default 4,8,12,16)")
    b.add_argument("--workers", type=_at_least_one, help="simulations in parallel (default: one per core)")
    b.add_argument("--laws", type=lambda text: tuple(part.strip() for part in text.split(",") if part.strip()),
                   metavar="LAW,LAW,...", help="the resolutions to fly: stall, detour, detour-only, pairs, obstacles, plain (default: stall,plain)")
    b.add_argument("--json", action="store_true", help="print the figures and every run as one JSON line")
    b.set_defaults(func=_cmd_bench_crowds)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 for bad input)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ScenarioError, DesignError, MatchingError, RecordingError) as err:
        print(f"swarm {args.command}: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
