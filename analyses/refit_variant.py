"""Refit one variant to the human data: statsmodels summary, cross-validation, fitted predictions.

    python analyses/refit_variant.py --variant full-efficient [--method lsq] [--fit-lapse]
        [--problems FILE] [--data FILE] [--experiment NAME] [--jobs N]

Predictions come from the model (cached on disk, so a second run is quick).
"""

from __future__ import annotations

import argparse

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
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache-dir", help="prediction cache (default: .cache/cogmodel)")
    args = parser.parse_args()

    problem_set = load_problems(args.problems)
    data = load_human_data(args.data, problem_set)
    wanted = set(data["problem"])
    problems = [p for p in problem_set.problems if p.id in wanted]
    preds = predict(problems, [preset(args.variant)], n_jobs=args.jobs, cache_dir=args.cache_dir)[
        args.variant
    ]
    for name, obs in experiments(data).items():
        if args.experiment and name != args.experiment:
            continue
        spec = make_spec(preds, obs, method=args.method, fit_lapse=args.fit_lapse or None)
        result = fit(spec)
        cv = cross_validate(spec)
        print(f"== {args.variant} on {name} ({result.likelihood} likelihood)")
        print(result.results.summary(title=f"{args.variant} / {name}"))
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
