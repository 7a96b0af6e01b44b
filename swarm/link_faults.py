"""The scenario's link faults as the receiving side applies them (the simulator and the agents alike).

A message is the neighbour state that agent ``sender`` produced at tick k (time t = k T). A fault of
edge {a, b} acts on the messages produced while it is active, start <= t < end, in both directions:
it loses a ``fraction`` of them (1: all, a dropped link) and delivers the rest ``delay`` seconds
late. Which messages a partial loss takes is :func:`unit_draw` of (sender, receiver, tick), compared
with the fraction: the same in every process and every run, so a lockstep run loses exactly the
messages its simulation loses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarm.fault_spec import LinkDelaySpec, LinkDropSpec, LinkLossSpec, fault_end

TIME_EPS = 1e-9
_MASK = (1 << 64) - 1


def unit_draw(sender: int, receiver: int, tick: int) -> float:
    """A number in [0, 1) fixed by (sender, receiver, tick): splitmix64 of the three, to 53 bits.

    Over the ticks of one directed link the draws are uniform to within sampling error (the
    fraction of draws below p over 10^4 ticks is p +- 0.01), which the tests check.
    """
    z = (sender * 0x9E3779B97F4A7C15 + receiver * 0xD1B54A32D192ED03 + tick * 0x8CB92BA72F3D8DD7) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    z ^= z >> 31
    return (z >> 11) / float(1 << 53)


@dataclass(frozen=True)
class LinkFault:
    """Edge {a, b} faulty for messages of start <= t < end (s; end = inf for good): a ``fraction`` of
    them lost, the rest ``delay`` s late."""

    edge: frozenset[int]
    start: float
    end: float
    fraction: float = 0.0
    delay: float = 0.0

    def covers(self, a: int, b: int, t: float) -> bool:
        return self.edge == frozenset((a, b)) and self.start <= t + TIME_EPS < self.end


@dataclass(frozen=True)
class LinkFaults:
    """Every link fault of a scenario."""

    faults: tuple[LinkFault, ...] = ()

    @classmethod
    def of(cls, specs: list) -> LinkFaults:
        """The link faults among a scenario's ``faults`` (the others are not the links')."""
        out = []
        for f in specs:
            if isinstance(f, (LinkDropSpec, LinkLossSpec, LinkDelaySpec)):
                fraction = 1.0 if isinstance(f, LinkDropSpec) else f.fraction if isinstance(f, LinkLossSpec) else 0.0
                delay = f.delay if isinstance(f, LinkDelaySpec) else 0.0
                out.append(LinkFault(frozenset(f.edge), f.start, fault_end(f), fraction, delay))
        return cls(tuple(out))

    def lost(self, sender: int, receiver: int, tick: int, t: float) -> bool:
        """Whether the message of ``sender``'s tick ``tick`` (time t, s) to ``receiver`` is lost."""
        if not self.faults:
            return False
        return any(f.fraction > 0.0 and f.covers(sender, receiver, t) and unit_draw(sender, receiver, tick) < f.fraction
                   for f in self.faults)

    def delay(self, a: int, b: int, t: float) -> float:
        """The extra delay (s) of a message of edge {a, b} produced at time t: the faults' delays summed."""
        if not self.faults:
            return 0.0
        return sum(f.delay for f in self.faults if f.delay and f.covers(a, b, t))

    def delays(self, a: int, b: int) -> bool:
        """Whether any fault ever delays edge {a, b}."""
        return any(f.delay and f.edge == frozenset((a, b)) for f in self.faults)

    def kept_ticks(self, period: float) -> int:
        """How many ticks back a receiver keeps a neighbour's states (period in s): two, and as many
        as every delay summed can hold one back."""
        return 2 + math.ceil(sum(f.delay for f in self.faults) / period)
