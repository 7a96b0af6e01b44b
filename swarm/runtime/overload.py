"""Whether a run kept its control rate, and the warning ``swarm run`` prints when not.

A wall-clock agent steps on its vehicle's newest report; a report it never stepped on - it was
still busy, or the gateway forwarded only a newer one - is a missed tick (``missed_ticks``; a
lockstep run has none). A few are the machine's hiccups; many mean the host does not have the
CPU for this many agents at this rate, and then the commands reach the vehicles late and held for
several periods - outside what the safety filter's margins and the adaptive law assume (one
control period per command). On the 2-core reference host, 64 agents at 50 Hz miss about half
their ticks and their vehicles came within 0.6 m of each other (safety radius 0.5 m), and within
0.3 m at 25 Hz, while ``swarm sim`` of the same scenario keeps them 2.7 m apart.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

MISSED_WARNING_PCT = 1.0


def missed_pct(counters: Mapping[str, Any]) -> float:
    """Missed ticks as % of all ticks (stepped and missed) over every agent of a run's counters
    (``ticks`` and ``missed_ticks``, each {agent: count})."""
    missed = sum(counters["missed_ticks"].values())
    return 100.0 * missed / max(sum(counters["ticks"].values()) + missed, 1)


def overload_warning(counters: Mapping[str, Any], agents: int, rate_hz: float) -> str | None:
    """The warning for a run whose agents missed more than ``MISSED_WARNING_PCT`` % of their ticks, else None."""
    pct = missed_pct(counters)
    if pct <= MISSED_WARNING_PCT:
        return None
    return (f"warning: the agents missed {pct:.1f} % of their control ticks - this host did not run {agents} agents "
            f"at {rate_hz:g} Hz in real time, so commands reached the vehicles late and were held for several periods, "
            "which the safety filter and the adaptive law do not allow for; run fewer agents per host or a lower "
            "control rate (simulation.control_rate)")


def plant_lag_warning(lateness: Mapping[str, Any] | None, period_ms: float) -> str | None:
    """The warning for a wall-clock run whose bundled plant sent the reports of more than
    ``MISSED_WARNING_PCT`` % of its periods more than a period late (``lateness`` as :func:`sim_plant.server.lateness_summary`
    gives it), else None.

    Such a report reaches the agents together with the next one, so every agent misses that tick
    at once: the host did not have the CPU to keep the simulated vehicles in real time either.
    """
    if lateness is None or 100.0 * lateness["behind"] <= MISSED_WARNING_PCT * lateness["periods"]:
        return None
    return (f"warning: the bundled plant sent the reports of {lateness['behind']} of its {lateness['periods']} periods more "
            f"than one control period ({period_ms:g} ms) late (p99 {lateness['p99']:.1f} ms, max {lateness['max']:.1f} ms): "
            "it did not keep real time on this host, and every agent missed those ticks at once")
