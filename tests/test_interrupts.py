"""A process blocked in Zenoh's channel receive still gives up at a deadline and stops on SIGTERM."""

import signal
import subprocess
import sys
import time

import pytest

CHILD = """
import signal, sys, time, zenoh
from swarm.runtime.interrupts import Interrupted, WaitTimeout, deadline, ignore_stop_signals, raise_on_stop_signals
try:
    with deadline(1.0):
        pass
except RuntimeError:
    print("deadline refused before setup", flush=True)
raise_on_stop_signals()


def timed_wait(sub, seconds):
    start = time.monotonic()
    try:
        with deadline(seconds):
            sub.handler.recv()
    except WaitTimeout:
        print(f"timeout after {time.monotonic() - start:.2f}", flush=True)


with zenoh.open(zenoh.Config()) as session:
    sub = session.declare_subscriber("test/never", zenoh.handlers.RingChannel(4))
    with deadline(5.0):  # leaves the timer set for 5 s: the next, shorter block must set it again
        pass
    timed_wait(sub, 0.3)
    with deadline(0.1):  # the timer fires after 0.1 s, inside the next block, which runs on to its end
        pass
    timed_wait(sub, 0.6)
    time.sleep(0.3)  # no block open: a timer still set must not raise
    with deadline(30.0):  # leaves the timer set for 30 s ...
        pass
    ignore_stop_signals()  # ... which the shutdown clears (a SIGALRM after Python's exit kills)
    print("timer after shutdown", signal.getitimer(signal.ITIMER_REAL)[0], flush=True)
    raise_on_stop_signals()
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
    short, moved_on = (float(line.split()[-1]) for line in lines[1:3])
    assert 0.3 <= short < 1.0
    assert 0.6 <= moved_on < 1.3
    assert "interrupted by SIGTERM" in " ".join(lines) and "swallowed" not in lines, (lines, err)
    assert "timer after shutdown 0.0" in " ".join(lines), lines
    assert proc.returncode == 0, err
