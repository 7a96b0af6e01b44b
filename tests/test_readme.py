"""The README as a newcomer reads it: short, its two fresh-machine commands first, every command it
shows run in order from a fresh folder, and every command of its table a real one with the flags it
names (the fresh-machine setup itself is what CI runs)."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def sh_blocks() -> list[str]:
    return re.findall(r"```sh\n(.*?)```", README.read_text(), flags=re.S)


def swarm(*args: str, cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.timeout(60)
def test_the_readme_is_short_and_opens_with_the_two_fresh_machine_commands():
    text = README.read_text()
    assert len(text.splitlines()) <= 250
    main_job, tests = sh_blocks()[:2]
    assert main_job.startswith("python3 -m venv .venv && .venv/bin/pip install -q -e . && .venv/bin/swarm run ")
    assert tests.strip() == "python3 -m venv .venv && .venv/bin/pip install -q -e '.[test]' && .venv/bin/python -m pytest"
    assert text.index(main_job) < text.index("---\n")  # before anything else is said


@pytest.mark.timeout(1800)  # about 6 minutes on this host; generous for a slow one
def test_every_command_the_readme_shows_runs_from_a_fresh_folder(tmp_path: Path):
    (tmp_path / "deploy").symlink_to(ROOT / "deploy")
    (tmp_path / "docs" / "figures").mkdir(parents=True)
    main_job = sh_blocks()[0].strip().split(" && ")[-1].removeprefix(".venv/bin/")
    commands = [main_job] + [line for block in sh_blocks()[2:] for line in block.splitlines() if line.startswith("swarm ")]
    for command in commands:
        done = swarm(*shlex.split(command)[1:], cwd=tmp_path, timeout=900)
        assert done.returncode == 0, f"{command}\n{done.stdout[-1500:]}\n{done.stderr[-1500:]}"
    assert (tmp_path / "runs" / "ring_adaptive_filter" / "recording.mcap").stat().st_size > 0  # the main job's report
    assert (tmp_path / "runs" / "ring_adaptive_filter" / "metrics.json").exists()
    assert (tmp_path / "docs" / "figures" / "scene.png").read_bytes()[:4] == b"\x89PNG"  # the README's picture
    assert (ROOT / "docs" / "figures" / "scene.png").exists()


@pytest.mark.timeout(120)
def test_every_command_of_the_readmes_table_exists_with_the_flags_it_names():
    cells = re.findall(r"^\| (`swarm .+?`) \|", README.read_text(), flags=re.M)
    assert len(cells) >= 15
    for cell in cells:
        for command in re.findall(r"`(swarm [^`]+)`", cell):
            words = command.split()
            name = [w for w in words[1:3] if re.fullmatch(r"[a-z]+", w)][: 2 if words[1] == "bench" else 1]
            helped = swarm(*name, "--help", cwd=ROOT, timeout=60)
            assert helped.returncode == 0, command
            for flag in re.findall(r"--[a-z][a-z-]*", command):
                assert flag in helped.stdout, f"{command}: {flag} is not in swarm {' '.join(name)} --help"
