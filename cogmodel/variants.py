"""The model variants and their parts, for use in new experiments: the one public import path.

    from cogmodel.variants import FULL_EFFICIENT, PYMUNK, Physics, predict
    ablation = FULL_EFFICIENT.swap("full-efficient-pymunk", physics=Physics(PYMUNK))
    preds = predict(problems, [FULL_EFFICIENT, ablation])  # {name: VariantPredictions}
    preds["full-efficient-pymunk"].p_one(np.array([1.0, 2.0]))  # (n_betas, n_problems)

A variant is a composition of a :class:`PlanSet` (the planner's options), a :class:`Physics`
(engine and stability settings), a cost (:class:`Makespan`, :class:`FullCost`, :class:`Effort`),
a choice rule (:class:`SumRule`, :class:`MeanRule`) and a :class:`Body` (robot and geometric
solver); :data:`PRESETS` holds the named ones. Every part holds all of its settings, so a
variant is the whole model: ``variant.describe()`` prints it.

Each part declares its fittable :class:`Parameter` s; a variant names them ``"choice.beta"``,
``"cost.fall"``:

    FULL_EFFICIENT.parameters()  # {"cost.multi_block": Parameter(...), ..., "choice.lapse": ...}
    stricter = FULL_EFFICIENT.with_values({"cost.fall": 2.0, "beta": 3.0})
    preds["full-efficient"].with_values({"cost.fall": 2.0})  # re-scored, no new rollouts

A new choice rule subclasses :class:`ClassRule` and writes ``p_classes`` (how the two classes'
costs give P(one hand)); its building blocks (:func:`degenerate` edge cases, :func:`mix_lapse`,
:func:`normalise_betas`) are here too; :func:`load_variant_file` reads a
file that defines ``VARIANTS`` (what ``cogmodel reproduce --variant-file`` runs).
"""

from cogmodel.geometry import GeometrySettings, RobotSpec
from cogmodel.model.choice import (
    BETA,
    LAPSE,
    P_UNSOLVED,
    ChoiceRule,
    ClassRule,
    MeanRule,
    SolutionCosts,
    SumRule,
    VariantPredictions,
    check_lapse,
    degenerate,
    mix_lapse,
    normalise_betas,
)
from cogmodel.model.costs import EFFORT_UNIT, Effort, FullCost, Makespan
from cogmodel.model.parameters import BETA_MAX, Parameter, parameters_of, set_values, values_of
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
    "BETA",
    "BETA_MAX",
    "DART",
    "EFFORT",
    "EFFORT_EFFICIENT",
    "EFFORT_UNIT",
    "FULL",
    "FULL_EFFICIENT",
    "FULL_EFFICIENT_MEAN",
    "FULL_EFFICIENT_PYMUNK",
    "FULL_PYMUNK",
    "LAPSE",
    "NO_PHYSICS",
    "PAPER_VARIANTS",
    "PRESETS",
    "PYMUNK",
    "P_UNSOLVED",
    "SYMBOLIC",
    "SYMBOLIC_EFFICIENT",
    "Body",
    "ChoiceRule",
    "ClassRule",
    "Effort",
    "Execution",
    "FullCost",
    "GeometrySettings",
    "Makespan",
    "MeanRule",
    "ModelRun",
    "Parameter",
    "Physics",
    "PlanSet",
    "RobotSpec",
    "SolutionCosts",
    "StabilitySettings",
    "SumRule",
    "Variant",
    "VariantPredictions",
    "check_lapse",
    "degenerate",
    "load_variant_file",
    "mix_lapse",
    "normalise_betas",
    "parameters_of",
    "predict",
    "preset",
    "run_model",
    "set_values",
    "values_of",
]
