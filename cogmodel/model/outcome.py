"""What happened to one plan under one physics setting: the value costs are computed from."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from cogmodel.physics import PerceivedStability
from cogmodel.symbolic.plan import Plan

Failure = Literal["geometry", "fall"]


@dataclass(frozen=True)
class PlanOutcome:
    """A plan after geometry and physics (either may be skipped: see ``engine`` and ``effort``).

    ``survived`` is False when the plan was discarded, with ``reason`` saying why (geometry
    infeasible, or a fall the rest of the plan cannot recover from). ``falls`` lists the
    timestamps after which the configuration fell and the plan recovered from the settled state
    (``lift_falls`` those that fell as a load was lifted).
    ``effort`` is the motion's effort (kinetic energy integrated over time, J s) or None when
    no geometry was computed.
    """

    plan: Plan
    engine: str
    survived: bool
    falls: tuple[int, ...] = ()
    effort: float | None = None
    reason: str | None = None
    #: Why it was discarded: "geometry" (the body cannot execute it) or "fall" (None: survived).
    failure: Failure | None = None
    #: The body executed the plan's mirror image (hands swapped): see ``Body.choose_hands``.
    mirrored: bool = False
    #: With ``Body.choose_hands``: the efforts (J s) of the plan's own assignment and of its
    #: mirror image, each None if that assignment did not survive; else None.
    assignment_efforts: tuple[float | None, float | None] | None = None
    #: With a perception: P(stable) of every configuration checked, in order (up to the one
    #: that discarded the plan); None under deterministic physics.
    perceived: tuple[PerceivedStability, ...] | None = None
    #: With ``Physics.check_lifts``: the timestamps whose lifted-load configuration (a moment
    #: in, the load just raised off its support) fell and the plan recovered.
    lift_falls: tuple[int, ...] = ()

    @property
    def recoverable_falls(self) -> int:
        return len(self.falls) + len(self.lift_falls)

    @property
    def expected_falls(self) -> float:
        """The expected number of falls: the sum over configurations of 1 - P(stable) with a
        perception, else the count of recoverable falls (P(stable) 0 or 1)."""
        if self.perceived is None:
            return float(self.recoverable_falls)
        return sum(1.0 - c.p_stable for c in self.perceived)

    @property
    def p_stable(self) -> float | None:
        """P(no configuration falls): the product of the configurations' P(stable), their
        perceptual noise being independent (None under deterministic physics)."""
        if self.perceived is None:
            return None
        return math.prod(c.p_stable for c in self.perceived)

    @property
    def p_stable_se(self) -> float | None:
        """Monte-Carlo standard error of :attr:`p_stable` (delta method over the factors)."""
        if self.perceived is None:
            return None
        ps = [c.p_stable for c in self.perceived]
        terms = [
            (c.se * math.prod(ps[:i] + ps[i + 1 :])) ** 2 for i, c in enumerate(self.perceived)
        ]
        return math.sqrt(sum(terms))
