"""The lesion table: every variant against every experiment (r with CI, CV r, beta, AIC).

    python analyses/lesion_table.py [--variants NAME ...] [--samples 2000] [--seed 0]
        [--problems FILE] [--data FILE] [--jobs N] [--csv FILE]

Prints the markdown table of the report (by default the paper's four models; pass --variants to
add the ablations) and optionally writes the fits as CSV.
"""

from __future__ import annotations

import argparse

from cogmodel.fitting import analyse
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.report.report import comparison_markdown, tests_markdown
from cogmodel.scene import DEFAULT_PROBLEMS, load_problems
from cogmodel.variants import PAPER_VARIANTS, PRESETS, predict, preset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", nargs="+", choices=list(PRESETS), default=PAPER_VARIANTS)
    parser.add_argument("--samples", type=int, default=2_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--problems", default=str(DEFAULT_PROBLEMS))
    parser.add_argument("--data", default=str(DEFAULT_DATA))
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache-dir", help="prediction cache (default: .cache/cogmodel)")
    parser.add_argument("--csv", help="also write the fits table here")
    args = parser.parse_args()

    problem_set = load_problems(args.problems)
    data = load_human_data(args.data, problem_set)
    wanted = set(data["problem"])
    problems = [p for p in problem_set.problems if p.id in wanted]
    preds = predict(
        problems, [preset(n) for n in args.variants], n_jobs=args.jobs, cache_dir=args.cache_dir
    )
    result = analyse(preds, data, n_samples=args.samples, seed=args.seed, progress=True)
    print(comparison_markdown(result))
    if result.comparisons:
        print()
        print(tests_markdown(result))
    if args.csv:
        result.fits_table().to_csv(args.csv, index=False, float_format="%.6f")


if __name__ == "__main__":
    main()
