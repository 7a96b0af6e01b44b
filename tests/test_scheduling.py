"""Agents switch to SCHED_BATCH, and keep a policy the deployment chose."""

import os
import subprocess
import sys

import pytest

CHILD = """
import os, sys
from swarm.runtime.scheduling import use_batch_scheduling
changed = use_batch_scheduling()
print(changed, os.sched_getscheduler(0) == os.SCHED_BATCH)
"""


@pytest.mark.timeout(60)
@pytest.mark.skipif(not hasattr(os, "SCHED_BATCH"), reason="no SCHED_BATCH on this platform")
def test_default_policy_becomes_batch_and_a_chosen_one_stays():
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=30, check=True)
    assert out.stdout.split() == ["True", "True"]
    # the same child started under SCHED_IDLE (a policy some deployment chose) leaves it as it is
    idle = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=30, check=True,
                          preexec_fn=lambda: os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0)))
    assert idle.stdout.split() == ["False", "False"]
