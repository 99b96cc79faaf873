"""What happened to one plan under one physics setting: the value costs are computed from."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from cogmodel.symbolic.plan import Plan

Failure = Literal["geometry", "fall"]


@dataclass(frozen=True)
class PlanOutcome:
    """A plan after geometry and physics (either may be skipped: see ``engine`` and ``effort``).

    ``survived`` is False when the plan was discarded, with ``reason`` saying why (geometry
    infeasible, or a fall the rest of the plan cannot recover from). ``falls`` lists the
    timestamps after which the configuration fell and the plan recovered from the settled state.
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
    #: The body executed the plan's mirror image (hands swapped): see
    #: ``Body.mirror_if_infeasible``.
    mirrored: bool = False

    @property
    def recoverable_falls(self) -> int:
        return len(self.falls)
