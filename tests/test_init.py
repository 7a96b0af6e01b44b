"""`swarm init` writes a first scenario that validates, whose design holds, whose starts and targets
lie where the plant can be held, and that reaches its formation safely - with the obstacle it
suggests, too; it does not overwrite a file or take a swarm it cannot make."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.assembly import assemble
from swarm.authority_check import authority_warnings
from swarm.scenario import load_scenario
from swarm.scenario_template import MAX_AGENTS, MIN_AGENTS, scenario_text


def swarm(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args], cwd=cwd, capture_output=True, text=True, timeout=200)


@pytest.mark.timeout(120)
def test_every_size_validates_within_the_authority_radius(tmp_path: Path):
    for n in range(MIN_AGENTS, MAX_AGENTS + 1):
        path = tmp_path / f"s{n}.toml"
        path.write_text(scenario_text(path.stem, n))
        asm = assemble(load_scenario(path))
        assert len(asm.ids) == n and asm.graph.is_connected() and authority_warnings(asm) == [], n


@pytest.mark.timeout(400)
def test_a_first_scenario_flies_safely_into_its_formation_with_and_without_its_obstacle(tmp_path: Path):
    for n, obstacle in ((5, False), (16, False), (4, True)):
        done = swarm("init", f"first{n}.toml", "--agents", str(n), cwd=tmp_path)
        assert done.returncode == 0 and f"wrote first{n}.toml: {n} agents" in done.stdout, done.stderr
        path = tmp_path / f"first{n}.toml"
        if obstacle:  # uncomment the suggested obstacle, as its comment says
            path.write_text("\n".join(line.removeprefix("# ") if line.startswith(("# [[obstacles]]", "# shape", "# center",
                                                                                  "# radius")) else line
                                      for line in path.read_text().splitlines()))
        sim = swarm("sim", path.name, "--quiet", "--no-plots", cwd=tmp_path)
        assert sim.returncode == 0, sim.stderr
        metrics = json.loads((tmp_path / "runs" / f"first{n}" / "metrics.json").read_text())
        assert metrics["safe"] and metrics["converged"], (n, obstacle)
        assert (metrics["min_h"] is not None) == obstacle


@pytest.mark.timeout(60)
def test_init_keeps_an_existing_file_and_refuses_a_size_it_cannot_make(tmp_path: Path):
    (tmp_path / "mine.toml").write_text("keep me")
    done = swarm("init", "mine.toml", cwd=tmp_path)
    assert done.returncode == 2 and "mine.toml exists (--force overwrites it)" in done.stderr
    assert (tmp_path / "mine.toml").read_text() == "keep me"
    done = swarm("init", "one.toml", "--agents", "1", cwd=tmp_path)
    assert done.returncode == 2 and "--agents: 2 to 16, not 1" in done.stderr and not (tmp_path / "one.toml").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.toml"]  # no draft left behind
