"""Costs and variants: s, f and effort from an outcome; variants compose, compare and swap."""

from __future__ import annotations

import pytest

from cogmodel.errors import CogmodelError
from cogmodel.model.outcome import PlanOutcome
from cogmodel.symbolic.plan import Move, Plan, Step
from cogmodel.variants import (
    DART,
    FULL,
    FULL_EFFICIENT,
    NO_PHYSICS,
    PAPER_VARIANTS,
    PRESETS,
    SYMBOLIC,
    SYMBOLIC_EFFICIENT,
    Effort,
    FullCost,
    Makespan,
    MeanRule,
    Physics,
    PlanSet,
    SumRule,
    Variant,
    preset,
)

# Two timestamps: lift R (carrying Y) with the right hand, then set it on the table.
PLAN = Plan(
    1,
    (
        Step(1, Move("grasp", "R", "handR", carried=("Y",))),
        Step(2, Move("fix", "R", "handR", "table", carried=("Y",))),
        Step(2, Move("grasp", "B", "handL")),
        Step(3, Move("fix", "B", "handL", "R")),
    ),
)


def test_costs() -> None:
    outcome = PlanOutcome(PLAN, "dart", True, falls=(2,), effort=3.0)
    assert Makespan()(outcome) == 3.0
    assert FullCost()(outcome) == 3.0 + 0.5 * 1 + 0.5 * 1
    assert FullCost(multi_block=1.0, fall=0.0)(outcome) == 4.0
    assert Effort(unit=1.5)(outcome) == pytest.approx(2.0)
    with pytest.raises(ValueError):
        Effort()(PlanOutcome(PLAN, "none", True))
    with pytest.raises(ValueError):
        Effort(unit=0.0)


def test_paper_presets() -> None:
    assert set(PAPER_VARIANTS) <= set(PRESETS)
    for name in ("full-pymunk", "full-efficient-pymunk", "effort", "effort-efficient"):
        assert name in PRESETS
    assert SYMBOLIC.plan_set == PlanSet("all") and SYMBOLIC.physics == NO_PHYSICS
    assert SYMBOLIC_EFFICIENT.cost == Makespan() and not SYMBOLIC_EFFICIENT.needs_geometry
    assert FULL_EFFICIENT.cost == FullCost() and FULL_EFFICIENT.physics.engine is DART
    assert FULL.needs_geometry and PRESETS["effort"].cost == Effort()
    # a symbolic variant scored by effort still needs the motion
    assert SYMBOLIC.swap("symbolic-effort", cost=Effort()).needs_geometry
    assert all(isinstance(v.choice, SumRule) for v in PRESETS.values() if "mean" not in v.name)
    assert preset("full") is FULL
    with pytest.raises(CogmodelError, match="known variants"):
        preset("nope")


def test_variants_compare_by_parts_and_a_lesion_is_a_swap() -> None:
    lesion = FULL_EFFICIENT.swap("no-physics", physics=NO_PHYSICS)
    assert lesion.physics == NO_PHYSICS and lesion.cost == FULL_EFFICIENT.cost
    assert lesion != FULL_EFFICIENT
    same = Variant("another-name", PlanSet("efficient"), Physics(DART), FullCost(), SumRule())
    assert same == FULL_EFFICIENT and hash(same) == hash(FULL_EFFICIENT)
    assert FULL_EFFICIENT.swap("m", choice=MeanRule()) != FULL_EFFICIENT
    assert FullCost(fall=1.0) != FullCost()
    assert "FullCost(multi_block=0.5, fall=0.5)" in FULL_EFFICIENT.describe()
    with pytest.raises(ValueError):
        Physics("bullet")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        PlanSet("some")  # type: ignore[arg-type]
