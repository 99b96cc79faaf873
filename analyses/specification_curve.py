"""The specification curve of the paper's claims: in how many specifications does each hold?

    PYTHONPATH=$PWD python analyses/specification_curve.py [--quick] [--only CHOICE=A,B]
        [--samples 1000] [--seed 0] [--jobs N] [--out DIR] [--problems FILE] [--data FILE]

Runs the grid of :mod:`cogmodel.multiverse` (the paper's four variants under every combination of
Fix rule, plan-set bound, choice rule, temperature, lapse, physics and stability threshold),
prints one sentence per claim, and writes nothing unless ``--out`` is given (then
specifications.csv, specifications.md and fig_specifications.png, as `cogmodel multiverse`).
"""

from __future__ import annotations

import argparse

from cogmodel import multiverse
from cogmodel.commands.multiverse import DEFAULT_SAMPLES, parse_only
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.scene import DEFAULT_PROBLEMS, load_problems


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the small subset (QUICK)")
    parser.add_argument("--only", action="append", default=[], metavar="CHOICE=A,B")
    parser.add_argument("--samples", type=int, default=DEFAULT_SAMPLES)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", help="write the CSV, markdown and figure here")
    parser.add_argument("--problems", default=str(DEFAULT_PROBLEMS))
    parser.add_argument("--data", default=str(DEFAULT_DATA))
    parser.add_argument("--cache-dir", help="prediction cache (default: .cache/cogmodel)")
    args = parser.parse_args()

    problem_set = load_problems(args.problems)
    data = load_human_data(args.data, problem_set)
    wanted = set(data["problem"])
    problems = [p for p in problem_set.problems if p.id in wanted]
    specs = multiverse.select(parse_only(args.only), args.quick)
    result = multiverse.run(
        problems,
        data,
        specs,
        n_samples=args.samples,
        seed=args.seed,
        cache_dir=args.cache_dir,
        n_jobs=args.jobs,
        progress=True,
    )
    if args.out:
        multiverse.write(result, args.out)
    print(f"{len(specs)} specifications, {args.samples} bootstrap samples, seed {args.seed}:")
    for sentence in result.sentences():
        print(f"  {sentence}")


if __name__ == "__main__":
    main()
