"""Progress as a user sees it: redrawn in place on a terminal, one plain line per update in a pipe
(CI, a log), with events on lines of their own."""

import io
import os
import pty
import subprocess
import sys

import pytest

from swarm.progress import CLEAR, Progress

from conftest import SCENARIOS


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.timeout(30)
def test_on_a_terminal_the_line_is_redrawn_and_events_go_above_it():
    screen = Terminal()
    bar = Progress(screen)
    bar.show("t 1")
    bar.say("agent 3: restarted", stream=screen)
    bar.show("t 2")
    bar.end()
    assert screen.getvalue() == f"{CLEAR}t 1{CLEAR}agent 3: restarted\nt 1{CLEAR}t 2\n"
    piped = io.StringIO()
    bar = Progress(piped)
    bar.show("t 1")
    bar.say("event", stream=piped)
    bar.show("t 2")
    bar.end()
    assert piped.getvalue() == "t 1\nevent\nt 2\n"


@pytest.mark.timeout(120)
def test_swarm_sim_redraws_its_progress_on_a_terminal_and_prints_lines_in_a_pipe(tmp_path):
    argv = [sys.executable, "-m", "swarm.cli", "sim", str(SCENARIOS / "copter_4.toml"), "--set", "simulation.duration=4",
            "--no-plots", "--out", str(tmp_path)]
    piped = subprocess.run(argv, capture_output=True, text=True, timeout=100)
    assert piped.returncode == 0 and CLEAR not in piped.stdout
    assert sum(line.startswith("  t = ") for line in piped.stdout.splitlines()) >= 4  # one a second of flight
    main, sub = pty.openpty()
    proc = subprocess.Popen(argv, stdout=sub, stderr=subprocess.DEVNULL)
    os.close(sub)
    out = b""
    while True:
        try:
            chunk = os.read(main, 4096)
        except OSError:  # the terminal's other end closed
            break
        if not chunk:
            break
        out += chunk
    assert proc.wait(timeout=60) == 0
    text = out.decode()
    progress = text[text.index("simulating"):text.index("{")]
    assert progress.count(CLEAR) >= 4 and progress.count("\n") == 2  # the heading's line, the last progress line's
