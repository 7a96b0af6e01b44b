"""CPU scheduling policy of agent processes.

Every agent wakes at the same moment (its vehicle's telemetry of the tick) and runs for well under a
millisecond. Under Linux's default policy a waking task may preempt the one running, so with many
agents per core each tick is cut into pieces that evict each other's caches. ``SCHED_BATCH`` - the
normal policy without wake-up preemption, and available without privileges - lets each agent finish
its tick once it runs; measured on a 2-core machine with 32 agents at 50 Hz it cut the agents' CPU
and the share of missed ticks in every paired run.
"""

from __future__ import annotations

import os


def use_batch_scheduling() -> bool:
    """Run the calling thread, and the threads it starts later, under ``SCHED_BATCH``.

    Only when it runs under the default policy: a policy set by the deployment (say a real-time
    one from a service unit) is kept. Returns whether the policy changed. Call it before the Zenoh
    session opens, so that Zenoh's I/O thread inherits it.
    """
    batch = getattr(os, "SCHED_BATCH", None)
    if batch is None or os.sched_getscheduler(0) != os.SCHED_OTHER:
        return False
    try:
        os.sched_setscheduler(0, batch, os.sched_param(0))
    except OSError:
        return False
    return True
