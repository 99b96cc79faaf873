"""Bootstrap a paired comparison of two variants: difference in r, its CI and the p-value.

    python analyses/bootstrap_comparison.py full-efficient symbolic [--samples 10000] [--seed 0]
        [--problems FILE] [--data FILE] [--jobs N]

Both variants are refitted on the very same resamples; the p-values are those of
:func:`cogmodel.fitting.difference_test` (the centred bootstrap test, two- and one-sided, and the
percentile p, the share of resamples in which the first variant's r is not above the second's).
"""

from __future__ import annotations

import argparse

from cogmodel.fitting import analyse
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.report.report import tests_markdown
from cogmodel.scene import DEFAULT_PROBLEMS, load_problems
from cogmodel.variants import PRESETS, predict, preset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("variant_a", choices=list(PRESETS))
    parser.add_argument("variant_b", choices=list(PRESETS))
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--problems", default=str(DEFAULT_PROBLEMS))
    parser.add_argument("--data", default=str(DEFAULT_DATA))
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache-dir", help="prediction cache (default: .cache/cogmodel)")
    args = parser.parse_args()
    if args.variant_a == args.variant_b:
        parser.error("compare two different variants")

    problem_set = load_problems(args.problems)
    data = load_human_data(args.data, problem_set)
    wanted = set(data["problem"])
    problems = [p for p in problem_set.problems if p.id in wanted]
    names = [args.variant_a, args.variant_b]
    preds = predict(
        problems, [preset(n) for n in names], n_jobs=args.jobs, cache_dir=args.cache_dir
    )
    result = analyse(
        preds,
        data,
        n_samples=args.samples,
        seed=args.seed,
        comparisons=[(args.variant_a, args.variant_b)],
        progress=True,
    )
    for (variant, experiment), boot in result.boot.items():
        lo, hi = boot.ci()
        r = result.fits[variant, experiment].r
        print(f"{variant:<24} {experiment:<10} r = {r:.3f} [{lo:.3f}, {hi:.3f}]")
    print(tests_markdown(result))


if __name__ == "__main__":
    main()
