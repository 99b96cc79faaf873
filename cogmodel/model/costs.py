"""Cost parts: what a plan costs, computed from its :class:`PlanOutcome`.

Each cost is a frozen dataclass whose fields are its parameters, so two costs are equal exactly
when they compute the same thing (and a variant's cache key and report label follow). The fields
a fit may change are declared in ``parameters`` (:mod:`cogmodel.model.parameters`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

from cogmodel.model.outcome import PlanOutcome
from cogmodel.model.parameters import Parameter

#: Effort (J s) that counts as one cost unit: the mean effort of one timestamp of the surviving
#: efficient plans under DART, 0.2150 J s over the 464 surviving plans of the 34 problems
#: (``benchmarks/bench_predict.py`` prints it; geometry and plan sets of 2026-12-15). With
#: it an effort cost is on the scale of the makespan s (a typical timestamp costs about 1), so
#: the same beta means about the same for both costs.
EFFORT_UNIT = 0.2150


class Cost(Protocol):
    """A plan's cost; ``needs_geometry`` says whether it reads the motion."""

    name: ClassVar[str]
    needs_geometry: ClassVar[bool]

    def __call__(self, outcome: PlanOutcome) -> float: ...


@dataclass(frozen=True)
class Makespan:
    """s, the paper's symbolic complexity: the number of timestamps."""

    name: ClassVar[str] = "s"
    needs_geometry: ClassVar[bool] = False
    parameters: ClassVar[tuple[Parameter, ...]] = ()

    def __call__(self, outcome: PlanOutcome) -> float:
        return float(outcome.plan.makespan)


@dataclass(frozen=True)
class FullCost:
    """f, the paper's full cost: s plus a surcharge per multi-block move and per recovered fall.

    Both surcharges are in cost units (timestamps of s). Under probabilistic physics the fall
    surcharge is paid per *expected* fall (:attr:`PlanOutcome.expected_falls`, the sum of
    1 - P(stable) over the plan's configurations); without noise that is the count of recovered
    falls. Their fitting bounds, [0, 5], run from
    no surcharge to five timestamps, longer than any detour the planner allows
    (``max_extra_moves`` 2 adds two timestamps), so the upper bound is "never worth it".
    """

    multi_block: float = 0.5
    fall: float = 0.5
    name: ClassVar[str] = "f"
    needs_geometry: ClassVar[bool] = False
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("multi_block", 0.0, 5.0, "cost per move", "surcharge per multi-block move"),
        Parameter("fall", 0.0, 5.0, "cost per fall", "surcharge per (expected) recovered fall"),
    )

    def __call__(self, outcome: PlanOutcome) -> float:
        plan = outcome.plan
        return (
            plan.makespan
            + self.multi_block * plan.multi_block_moves
            + self.fall * outcome.expected_falls
        )


@dataclass(frozen=True)
class Effort:
    """The motion's effort in units of ``unit`` J s (see :data:`EFFORT_UNIT`).

    ``unit`` only rescales every cost, so together with beta only beta / unit is identifiable:
    fit it with beta fixed, never both (the fitting layer refuses). Bounds [0.01, 10] J s span
    from about a twentieth to about fifty times :data:`EFFORT_UNIT`.
    """

    unit: float = EFFORT_UNIT
    name: ClassVar[str] = "effort"
    needs_geometry: ClassVar[bool] = True
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("unit", 0.01, 10.0, "J s", "effort that counts as one cost unit"),
    )

    def __post_init__(self) -> None:
        if self.unit <= 0:
            raise ValueError(f"Effort.unit must be positive, got {self.unit}")

    def __call__(self, outcome: PlanOutcome) -> float:
        if outcome.effort is None:
            raise ValueError(f"plan of problem {outcome.plan.problem} has no motion to score")
        return outcome.effort / self.unit
