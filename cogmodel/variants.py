"""The model variants and their parts, for use in new experiments.

    from cogmodel.variants import FULL_EFFICIENT, Physics, predict
    ablation = FULL_EFFICIENT.swap("full-efficient-pymunk", physics=Physics("pymunk"))
    preds = predict(problems, [FULL_EFFICIENT, ablation])  # {name: VariantPredictions}
    preds["full-efficient-pymunk"].p_one(np.array([1.0, 2.0]))  # (n_betas, n_problems)

A variant is a composition of a :class:`PlanSet`, a :class:`Physics`, a cost
(:class:`Makespan`, :class:`FullCost`, :class:`Effort`) and a choice rule (:class:`SumRule`,
:class:`MeanRule`); :data:`PRESETS` holds the named ones.
"""

from cogmodel.model.choice import MeanRule, SolutionCosts, SumRule, VariantPredictions
from cogmodel.model.costs import EFFORT_UNIT, Effort, FullCost, Makespan
from cogmodel.model.predict import ModelRun, predict, run_model
from cogmodel.model.variants import (
    EFFORT,
    EFFORT_EFFICIENT,
    FULL,
    FULL_EFFICIENT,
    FULL_EFFICIENT_MEAN,
    FULL_EFFICIENT_PYMUNK,
    FULL_PYMUNK,
    PAPER_VARIANTS,
    PRESETS,
    SYMBOLIC,
    SYMBOLIC_EFFICIENT,
    Physics,
    PlanSet,
    Variant,
    preset,
)

__all__ = [
    "EFFORT",
    "EFFORT_EFFICIENT",
    "EFFORT_UNIT",
    "FULL",
    "FULL_EFFICIENT",
    "FULL_EFFICIENT_MEAN",
    "FULL_EFFICIENT_PYMUNK",
    "FULL_PYMUNK",
    "PAPER_VARIANTS",
    "PRESETS",
    "SYMBOLIC",
    "SYMBOLIC_EFFICIENT",
    "Effort",
    "FullCost",
    "Makespan",
    "MeanRule",
    "ModelRun",
    "Physics",
    "PlanSet",
    "SolutionCosts",
    "SumRule",
    "Variant",
    "VariantPredictions",
    "predict",
    "preset",
    "run_model",
]
