"""The run's own tables: every solution with its verdict, and P(one hand) per problem.

``solutions.csv`` and ``predictions.csv`` are formatted here, from a :class:`ModelRun`, so the
model layer computes and the report layer writes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from cogmodel.fileio import write_rows
from cogmodel.model.choice import VariantPredictions
from cogmodel.model.costs import FullCost
from cogmodel.model.outcome import PlanOutcome
from cogmodel.model.predict import ModelRun

SOLUTIONS_CSV = "solutions.csv"
PREDICTIONS_CSV = "predictions.csv"
SOLUTION_COLUMNS = (
    "problem",
    "variant",
    "solution",
    "hands",
    "s",
    "f",
    "effort",
    "cost",
    "survived",
    "stable",
    "recoverable_falls",
    "fall_times",
    "p_stable",
    "p_stable_se",
    "reason",
    "mirrored",
    "effort_own",
    "effort_mirror",
    "plan",
)
#: ``p_one_hand_se``: the Monte-Carlo standard error of ``p_one_hand`` for a sampled plan set
#: (``PlanSet(method="sampled")``, sum rule), empty for an enumerated one.
PREDICTION_COLUMNS = (
    "problem",
    "variant",
    "beta",
    "p_one_hand",
    "p_one_hand_se",
    "n_one_hand",
    "n_two_hand",
)


def fall_times(o: PlanOutcome) -> str:
    """The timestamps of the recovered falls in order, one that fell as its load was lifted
    (a moment into the timestamp) as ``lift:t``."""
    times = [(t, 1, str(t)) for t in o.falls] + [(t, 0, f"lift:{t}") for t in o.lift_falls]
    return " ".join(text for *_, text in sorted(times))


def assignment_efforts(o: PlanOutcome) -> dict[str, str]:
    """The ``effort_own`` and ``effort_mirror`` cells of an outcome."""
    efforts = o.assignment_efforts or (None, None)
    return {
        f"effort_{which}": "" if e is None else f"{e:.6g}"
        for which, e in zip(("own", "mirror"), efforts, strict=True)
    }


def solution_rows(run: ModelRun) -> list[dict[str, object]]:
    """One row per problem x variant x solution (discarded ones included, with the reason).

    ``stable`` is empty when the variant checks no physics; ``effort`` when it computes no motion;
    ``mirrored`` says the body executed the plan with its hands swapped (the cheaper assignment
    that survives: see ``Body.choose_hands``); ``effort_own`` and ``effort_mirror`` are the
    two assignments' efforts (empty where one did not survive, or no motion was computed).
    ``p_stable`` (variants with a perception only) is the product of
    the P(stable) of the configurations the plan went through (up to the one that discarded it),
    ``p_stable_se`` its Monte-Carlo standard error.
    """
    rows: list[dict[str, object]] = []
    f_cost = FullCost()
    for v in run.variants:
        for i in run.problems:
            for j, o in enumerate(run.outcomes[i][v.plan_set, v.execution]):
                rows.append(
                    {
                        "problem": i,
                        "variant": v.name,
                        "solution": j,
                        "hands": len(o.plan.hands),
                        "s": o.plan.makespan,
                        "f": f_cost(o),
                        "effort": "" if o.effort is None else f"{o.effort:.6g}",
                        "cost": f"{v.cost(o):.6g}" if o.survived else "",
                        "survived": o.survived,
                        "stable": "" if v.physics.engine is None else o.survived,
                        "recoverable_falls": o.recoverable_falls,
                        "fall_times": fall_times(o),
                        "p_stable": "" if o.p_stable is None else f"{o.p_stable:.4g}",
                        "p_stable_se": "" if o.p_stable_se is None else f"{o.p_stable_se:.3g}",
                        "reason": o.reason or "",
                        "mirrored": o.mirrored,
                        **assignment_efforts(o),
                        "plan": " ".join(f"{s.t}:{s.move}" for s in o.plan.steps),
                    }
                )
    return rows


def prediction_rows(
    predictions: dict[str, VariantPredictions], betas: Sequence[float]
) -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    b = np.asarray(betas, dtype=float)
    for vp in predictions.values():
        p, se = vp.p_one(b), vp.p_one_se(b)
        n_one, n_two = vp.n_one_hand(), vp.n_two_hand()
        for j, problem in enumerate(vp.problems):
            for k, beta in enumerate(b):
                rows.append(
                    {
                        "problem": problem,
                        "variant": vp.variant,
                        "beta": f"{beta:g}",
                        "p_one_hand": f"{p[k, j]:.6f}",
                        "p_one_hand_se": "" if np.isnan(se[k, j]) else f"{se[k, j]:.6f}",
                        "n_one_hand": int(n_one[j]),
                        "n_two_hand": int(n_two[j]),
                    }
                )
    return rows


def write_run_tables(run: ModelRun, out: Path, betas: Mapping[str, Sequence[float]]) -> list[Path]:
    """predictions.csv (each variant at its ``betas``) and solutions.csv, in ``out``."""
    rows = []
    for name, vp in run.predictions.items():
        rows += prediction_rows({name: vp}, betas[name])
    return [
        write_rows(out / PREDICTIONS_CSV, PREDICTION_COLUMNS, rows),
        write_rows(out / SOLUTIONS_CSV, SOLUTION_COLUMNS, solution_rows(run)),
    ]
