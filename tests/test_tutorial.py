"""docs/tutorial.md as a newcomer follows it: its scenario saved as five.toml in an empty folder, then
every ``swarm`` command of its shell blocks, in order, each checked to succeed."""

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"


def blocks(language: str) -> list[str]:
    """The tutorial's fenced blocks of ``language``, in order."""
    return re.findall(rf"```{language}\n(.*?)```", TUTORIAL.read_text(), flags=re.S)


@pytest.mark.timeout(600)
def test_every_command_of_the_tutorial_works_in_a_fresh_folder(tmp_path: Path):
    (scenario,) = blocks("toml")
    (tmp_path / "five.toml").write_text(scenario)
    commands = [line for block in blocks("sh") for line in block.splitlines() if line.startswith("swarm ")]
    assert [c.split()[1] for c in commands] == ["design", "sim", "run", "compare", "sim"]
    for command in commands:
        argv = [sys.executable, "-m", "swarm.cli", *shlex.split(command)[1:]]
        done = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=400)
        assert done.returncode == 0, f"{command}\n{done.stdout[-1500:]}\n{done.stderr[-1500:]}"
    for run in ("five", "five-net", "five-circulation"):
        metrics = json.loads((tmp_path / "runs" / run / "metrics.json").read_text())
        assert metrics["safe"], run
    simulated = json.loads((tmp_path / "runs" / "five" / "metrics.json").read_text())
    assert simulated["converged"] and simulated["max_tracking_error"] < 0.2  # within the tube, as the guide says
    assert (tmp_path / "runs" / "five" / "trajectories.png").exists()
