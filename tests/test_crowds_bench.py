"""The crowd scenarios are what the generator promises, and swarm bench crowds and swarm design say what they find."""

import json
import subprocess
import sys

import numpy as np
import pytest

from swarm.bench.crowds_scenarios import CLEARANCE, MIN_GAP, crowd_scenario
from swarm.graph import Graph

from conftest import SCENARIOS

pytestmark = pytest.mark.timeout(240)


@pytest.mark.parametrize("size", [4, 8, 12, 16])
def test_generated_scenarios_are_connected_clear_and_within_the_authority_radius(size):
    from swarm.assembly import assemble

    for index in range(5):
        s = crowd_scenario(3, size, index)
        assert s == crowd_scenario(3, size, index)  # the seed fixes it
        ids = [a.id for a in s.agents]
        assert Graph.from_edges(ids, s.graph.edges).is_connected()
        points = np.array([p for a in s.agents for p in (a.x0, a.target)])
        circles = [(np.array(o.center), o.radius) for o in s.obstacles]
        assert 2 <= len(circles) <= 5
        for k, (c, r) in enumerate(circles):
            assert np.linalg.norm(points - c, axis=1).min() >= r + CLEARANCE
            for c2, r2 in circles[k + 1:]:
                assert np.linalg.norm(c - c2) - r - r2 >= MIN_GAP
        radius = assemble(s).authority_radius
        assert np.linalg.norm(points, axis=1).max() < radius


@pytest.mark.parametrize("laws, expected", [(None, {"stall", "plain"}),
                                            ("detour,detour-only,pairs,obstacles", {"detour", "detour-only", "pairs", "obstacles"})])
def test_bench_crowds_prints_each_resolution_asked_for(tmp_path, laws, expected):
    argv = [sys.executable, "-m", "swarm.cli", "bench", "crowds", "--count", "1", "--sizes", "4", "--json"]
    done = subprocess.run(argv + ([] if laws is None else ["--laws", laws]), capture_output=True, text=True, timeout=200)
    assert done.returncode == 0, done.stderr
    fig = json.loads(done.stdout)
    assert {r["law"] for r in fig["rows"]} == expected
    assert set(fig["summary"]) == {f"4/{law}" for law in expected}
    for row in fig["rows"]:
        assert row["safe"] and row["converged"], row
        assert isinstance(row["reversals"], int) and isinstance(row["loops"], int) and row["loops"] >= 0, row
    for key, summary in fig["summary"].items():
        mine = [r for r in fig["rows"] if f"{r['size']}/{r['law']}" == key]
        assert summary["looped"] == sum(r["loops"] > 0 for r in mine)
        assert summary["reversals"] == [float(max(r["reversals"] for r in mine))] * 2  # one run: p50 = p90 = its figure


def test_swarm_design_names_an_agent_that_starts_outside_the_authority_radius(tmp_path):
    far = tmp_path / "far.toml"
    base = (SCENARIOS / "rates" / "ring_50hz.toml").resolve()
    far.write_text(f'extends = "{base}"\nname = "far"\n\n[[agents]]\nid = 1\nx0 = [-13.0, -1.0]\ntarget = [-2.0, 2.0]\n\n'
                   '[[agents]]\nid = 2\nx0 = [-8.0, -3.0]\ntarget = [2.0, 2.0]\n\n[[agents]]\nid = 3\nx0 = [-8.0, -6.0]\n'
                   'target = [2.0, -2.0]\n\n[[agents]]\nid = 4\nx0 = [-10.0, -6.0]\ntarget = [-2.0, -2.0]\n')
    done = subprocess.run([sys.executable, "-m", "swarm.cli", "design", str(far)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "authority radius: 11.90 m" in done.stdout
    warnings = [line for line in done.stdout.splitlines() if line.startswith("WARNING")]
    assert len(warnings) == 1 and "agent 1 starts 13.04 m from the origin" in warnings[0] and "11.90 m" in warnings[0]


CROWDS = SCENARIOS / "crowds"


def flown(name: str, *overrides: str) -> dict:
    from swarm.assembly import assemble
    from swarm.scenario import load_scenario
    from swarm.sim.run import metrics_of
    from swarm.sim.simulator import simulate

    asm = assemble(load_scenario(CROWDS / f"{name}.toml", list(overrides)))
    return metrics_of(asm, simulate(asm))


PAIRS = ("filter.resolution.mode=circulation", "filter.resolution.pairs=true")


PLAIN = ("filter.resolution.mode=none",)


def test_a_tube_against_pair_deadlock_stalls_the_plain_filter_and_circulation_resolves_it():
    plain = flown("tube_pair_deadlock", *PLAIN)
    assert plain["safe"] and not plain["converged"] and plain["final_formation_error"] > 5.0
    assert {s["id"] for s in plain["stalled"]} == {1, 2, 3, 4}  # the coupling holds everyone short
    resolved = flown("tube_pair_deadlock", *PAIRS)
    assert resolved["safe"] and resolved["converged"] and resolved["stalled"] == []
    assert resolved["min_h"] > 0.0 and resolved["min_interagent_distance"] > resolved["safety_radius"]


STALL = ("filter.resolution.mode=stall",)
DETOUR = ("filter.resolution.mode=stall", "filter.resolution.detour=1.5")


def test_the_tube_against_pair_deadlock_stalls_the_plain_filter_and_is_resolved_once_the_stall_is_detected():
    plain = flown("tube_pair_deadlock", *PLAIN)
    assert plain["safe"] and not plain["converged"] and plain["final_formation_error"] > 5.0
    for remedy in ((), STALL, DETOUR):  # the default (stall); leave the coupling; the same with a detour waypoint
        resolved = flown("tube_pair_deadlock", *remedy)
        assert resolved["safe"] and resolved["converged"] and resolved["stalled"] == [], remedy
        assert resolved["min_h"] > 0.0 and resolved["min_interagent_distance"] > resolved["safety_radius"]
        assert resolved["final_formation_error"] < 0.1


def test_the_stall_mode_refuses_the_paper_law():
    from swarm.scenario import load_scenario

    with pytest.raises(ValueError, match="stall needs controller.law"):
        load_scenario(CROWDS / "tube_pair_deadlock.toml", [*STALL, "controller.law=paper"])


def test_a_gap_narrower_than_the_tubes_is_reported_stalled_with_the_obstacles_it_rests_against():
    m = flown("narrow_gap", *PAIRS)
    assert m["safe"] and not m["converged"]
    assert {s["id"] for s in m["stalled"]} == {1, 2}
    for s in m["stalled"]:
        assert s["obstacle"] in (0, 1) and s["h"] < 1.0 and s["at"][0] < -2.0  # in the gap's mouth, on a tube


def test_an_outward_pull_past_the_authority_radius_is_held_inside_by_the_keep_in_ball():
    free = flown("outward_pull", "filter.keep_in=false")
    assert free["diverged"] and not free["safe"] and 4 in free["out_of_bounds"] and free["bound"] == pytest.approx(11.9)
    from swarm.assembly import assemble
    from swarm.scenario import load_scenario
    from swarm.sim.run import metrics_of
    from swarm.sim.simulator import simulate

    asm = assemble(load_scenario(CROWDS / "outward_pull.toml"))
    result = simulate(asm)
    held = metrics_of(asm, result)
    assert held["safe"] and held["converged"] and held["out_of_bounds"] == []
    assert held["min_h"] > 0.0 and held["min_interagent_distance"] > held["safety_radius"]
    reach = np.linalg.norm(result.series.z, axis=-1).max()  # every reference, every tick
    assert 11.0 < reach <= asm.authority_radius - asm.scenario.filter.tube + 1e-6  # pulled to the ball's edge, not past it
