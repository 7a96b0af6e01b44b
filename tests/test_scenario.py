"""Scenario loading: every shipped file validates; bad input names the key and the reason."""

import tomllib
from pathlib import Path

import pytest

from swarm.scenario import ScenarioError, load_scenario, parse_scenario

from conftest import SCENARIOS

BASE = SCENARIOS / "paper" / "ring_adaptive_filter.toml"


def all_scenarios():
    return sorted(SCENARIOS.rglob("*.toml"))


@pytest.mark.parametrize("path", all_scenarios(), ids=lambda p: str(p.relative_to(SCENARIOS)))
def test_shipped_scenarios_load(path):
    s = load_scenario(path)
    assert s.n >= 1 and len(s.agents) >= 1


def test_overrides_by_dotted_path():
    s = load_scenario(BASE, ["filter.alpha0=10", "agents.1.x0=[-7.5, -3.0]", 'controller.law="default"', "adaptation.Gamma4=5"])
    assert s.filter.alpha0 == 10
    assert s.agents[1].x0 == [-7.5, -3.0]
    assert s.controller.law == "default"


def errors_for(doc_changes: dict, overrides=()) -> str:
    doc = tomllib.loads(BASE.read_text())
    for key, value in doc_changes.items():
        node = doc
        parts = key.split(".")
        for part in parts[:-1]:
            node = node[int(part)] if part.isdigit() else node[part]
        if value is None:
            del node[parts[-1]]
        else:
            node[parts[-1]] = value
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc, "case.toml")
    return str(info.value)


@pytest.mark.parametrize(
    "change, expected",
    [
        ({"filter.alpha0": -1.0}, "filter.alpha0: Input should be greater than 0"),
        ({"plant.Xi": [[1.0, 2.0, 3.0]]}, "plant.Xi: expected shape (2, 2)"),
        ({"plant.Lambda": [[0.7, 0.1], [0.0, 0.7]]}, "plant.Lambda: must be diagonal"),
        ({"graph.edges": [[1, 2], [2, 9]]}, "graph.edges[1]: (2, 9) names an agent id"),
        ({"agents.2.x0": [1.0, 2.0, 3.0]}, "agents[2].x0: expected 2 values"),
        ({"agents.1.x0": [-4.0, -0.8]}, "agents[1].x0: starts inside obstacles[0]"),
        ({"controller.law": "magic"}, "controller.law: Input should be 'paper' or 'default'"),
        ({"simulation.control_rate": 300.0}, "simulation.control_rate: the period"),
        ({"simulation.dt": 0.01}, "simulation.dt: Input should be less than or equal to 0.001"),
        ({"reference": None}, "reference: Field required"),
        ({"filter.unknown": 1}, "filter.unknown: Extra inputs are not permitted"),
        ({"filter.alpha": 1.0}, "filter.alpha: Extra inputs are not permitted (did you mean alpha0?)"),
        ({"obstacles.0.radius": 0.0}, "obstacles[0].radius: Input should be greater than 0"),
        ({"controller.law": "default"}, "adaptation.Gamma4: required"),
        ({"adaptation.Gamma1": [[1.0, 2.0], [0.0, 1.0]]}, "adaptation.Gamma1: must be symmetric"),
        ({"adaptation.floor": 0.5}, "adaptation.floor: Input should be greater than or equal to 1"),
        ({"adaptation.floor": 40.0}, "adaptation: floor needs normalise = true"),
    ],
)
def test_errors_name_key_and_reason(change, expected):
    assert expected in errors_for(change)


def test_a_problem_set_by_set_says_so_and_a_directory_is_not_a_scenario(tmp_path: Path):
    with pytest.raises(ScenarioError, match=r"filter\.alpha0: Input should be greater than 0 \(from --set filter\.alpha0=-1\)"):
        load_scenario(BASE, ["filter.alpha0=-1"])
    with pytest.raises(ScenarioError, match="a directory, not a scenario file"):
        load_scenario(tmp_path)


def test_file_level_errors(tmp_path: Path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="expected KEY=VALUE"):
        load_scenario(BASE, ["filter.alpha0"])
    with pytest.raises(ScenarioError, match="not an index"):
        load_scenario(BASE, ["agents.9.x0=[0, 0]"])
