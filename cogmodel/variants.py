"""The model variants and their parts, for use in new experiments.

    from cogmodel.variants import FULL_EFFICIENT, PYMUNK, Physics, predict
    ablation = FULL_EFFICIENT.swap("full-efficient-pymunk", physics=Physics(PYMUNK))
    preds = predict(problems, [FULL_EFFICIENT, ablation])  # {name: VariantPredictions}
    preds["full-efficient-pymunk"].p_one(np.array([1.0, 2.0]))  # (n_betas, n_problems)

A variant is a composition of a :class:`PlanSet` (the planner's options), a :class:`Physics`
(engine and stability settings), a cost (:class:`Makespan`, :class:`FullCost`, :class:`Effort`),
a choice rule (:class:`SumRule`, :class:`MeanRule`) and a :class:`Body` (robot and geometric
solver); :data:`PRESETS` holds the named ones. Every part holds all of its settings, so a
variant is the whole model: ``variant.describe()`` prints it. This module is the one public
import path for building, running and loading variants.
"""

from cogmodel.geometry import GeometrySettings, RobotSpec
from cogmodel.model.choice import MeanRule, SolutionCosts, SumRule, VariantPredictions
from cogmodel.model.costs import EFFORT_UNIT, Effort, FullCost, Makespan
from cogmodel.model.parts import NO_PHYSICS, Body, Execution, Physics, PlanSet
from cogmodel.model.predict import ModelRun, predict, run_model
from cogmodel.model.variant_file import load_variant_file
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
    Variant,
    preset,
)
from cogmodel.physics import DART, PYMUNK, StabilitySettings

__all__ = [
    "DART",
    "EFFORT",
    "EFFORT_EFFICIENT",
    "EFFORT_UNIT",
    "FULL",
    "FULL_EFFICIENT",
    "FULL_EFFICIENT_MEAN",
    "FULL_EFFICIENT_PYMUNK",
    "FULL_PYMUNK",
    "NO_PHYSICS",
    "PAPER_VARIANTS",
    "PRESETS",
    "PYMUNK",
    "SYMBOLIC",
    "SYMBOLIC_EFFICIENT",
    "Body",
    "Effort",
    "Execution",
    "FullCost",
    "GeometrySettings",
    "Makespan",
    "MeanRule",
    "ModelRun",
    "Physics",
    "PlanSet",
    "RobotSpec",
    "SolutionCosts",
    "StabilitySettings",
    "SumRule",
    "Variant",
    "VariantPredictions",
    "load_variant_file",
    "predict",
    "preset",
    "run_model",
]
