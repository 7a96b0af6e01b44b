"""A process blocked in Zenoh's channel receive still gives up at a deadline and stops on SIGTERM."""

import signal
import subprocess
import sys
import time

import pytest

CHILD = """
import sys, time, zenoh
from swarm.runtime.interrupts import Interrupted, WaitTimeout, deadline, raise_on_stop_signals
try:
    with deadline(1.0):
        pass
except RuntimeError:
    print("deadline refused before setup", flush=True)
raise_on_stop_signals()
with zenoh.open(zenoh.Config()) as session:
    sub = session.declare_subscriber("test/never", zenoh.handlers.RingChannel(4))
    start = time.monotonic()
    try:
        with deadline(0.3):
            sub.handler.recv()
    except WaitTimeout:
        print(f"timeout after {time.monotonic() - start:.2f}", flush=True)
    print("blocking", flush=True)
    try:
        try:
            sub.handler.recv()
        except Exception:  # what message handling catches must not swallow the stop
            print("swallowed", flush=True)
    except Interrupted as err:
        print(f"interrupted by {err}", flush=True)
    sub.undeclare()
"""


@pytest.mark.timeout(60)
def test_deadline_and_sigterm_end_a_blocking_receive():
    proc = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = []
        while not lines or lines[-1] != "blocking":
            line = proc.stdout.readline()
            assert line, proc.stderr.read()
            lines.append(line.strip())
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    lines += out.split()
    assert lines[0] == "deadline refused before setup"
    waited = float(lines[1].split()[-1])
    assert 0.3 <= waited < 1.0
    assert "interrupted by SIGTERM" in " ".join(lines) and "swallowed" not in lines, (lines, err)
    assert proc.returncode == 0, err
