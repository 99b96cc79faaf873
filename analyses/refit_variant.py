"""Refit one variant to the human data: fit summary, cross-validation, fitted predictions.

    python analyses/refit_variant.py --variant full-efficient [--method lsq] [--fit-lapse]
        [--free NAME [NAME ...]] [--set NAME=VALUE ...]
        [--problems FILE] [--data FILE] [--experiment NAME] [--jobs N]

``--free beta cost.fall`` fits those parameters (default: beta); ``--set cost.multi_block=1``
fixes another at a value. Names are the variant's declared parameters (``beta``, ``lapse``,
``cost.fall``, ``cost.multi_block``, ``cost.unit``); an unknown one is an error listing them.
Predictions come from the model (cached on disk, so a second run is quick); cost parameters
re-score the cached outcomes without new rollouts.
"""

from __future__ import annotations

import argparse

from cogmodel.errors import CogmodelError
from cogmodel.fitting import METHODS, cross_validate, experiments, fit, make_spec
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.model.predict import predict
from cogmodel.model.variants import PRESETS, preset
from cogmodel.scene import DEFAULT_PROBLEMS, load_problems


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", default="full-efficient", choices=list(PRESETS))
    parser.add_argument("--problems", default=str(DEFAULT_PROBLEMS))
    parser.add_argument("--data", default=str(DEFAULT_DATA))
    parser.add_argument("--experiment", help="only this experiment (default: every one)")
    parser.add_argument("--method", choices=METHODS, default="ml")
    parser.add_argument("--fit-lapse", action="store_true")
    parser.add_argument("--free", nargs="+", metavar="NAME", help="parameters to fit")
    parser.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="fix a parameter"
    )
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache-dir", help="prediction cache (default: .cache/cogmodel)")
    args = parser.parse_args()
    try:
        fixed = {k: float(v) for k, v in (item.split("=", 1) for item in args.set)}
    except ValueError:
        parser.error(f"--set wants NAME=VALUE, got {args.set}")

    problem_set = load_problems(args.problems)
    data = load_human_data(args.data, problem_set)
    wanted = set(data["problem"])
    problems = [p for p in problem_set.problems if p.id in wanted]
    preds = predict(problems, [preset(args.variant)], n_jobs=args.jobs, cache_dir=args.cache_dir)[
        args.variant
    ]
    try:
        preds = preds.with_values(fixed)
    except CogmodelError as exc:
        parser.error(str(exc))
    for name, obs in experiments(data).items():
        if args.experiment and name != args.experiment:
            continue
        try:
            spec = make_spec(
                preds, obs, method=args.method, fit_lapse=args.fit_lapse or None, free=args.free
            )
        except CogmodelError as exc:
            parser.error(str(exc))
        result = fit(spec)
        cv = cross_validate(spec)
        print(result.summary())
        print(
            f"r = {result.r:.3f}, RMSE = {result.rmse:.3f}, AIC = {result.aic:.2f}, "
            f"BIC = {result.bic:.2f}; leave-one-problem-out r = {cv.r:.3f}, RMSE = {cv.rmse:.3f}"
        )
        print("problem  data   fitted  held-out")
        for j, problem in enumerate(obs.problems):
            fitted, held_out = result.predicted[j], cv.predicted[j]
            print(f"{problem:>7}  {obs.value[j]:.3f}  {fitted:.3f}   {held_out:.3f}")


if __name__ == "__main__":
    main()
