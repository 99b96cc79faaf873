"""The paper's own protocol: r of the four paper variants at beta = 1 (no fit, no lapse) beside
the values the paper reports, and its comparisons as bootstrap tests of the difference in r.

    python analyses/paper_protocol.py [--samples 10000] [--seed 0] [--no-participants]
        [--problems FILE] [--data FILE] [--jobs N] [--cache-dir DIR]

The same numbers as the "Paper protocol" section of `cogmodel reproduce`'s report (same seed,
same resamples), without the fits.
"""

from __future__ import annotations

import argparse

import pandas as pd

from cogmodel.fitting.bootstrap import TEST_METHOD
from cogmodel.fitting.protocol import PAPER_SOURCE, paper_protocol
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.scene import DEFAULT_PROBLEMS, load_problems
from cogmodel.variants import PAPER_VARIANTS, predict, preset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-participants", action="store_true")
    parser.add_argument("--problems", default=str(DEFAULT_PROBLEMS))
    parser.add_argument("--data", default=str(DEFAULT_DATA))
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache-dir", help="prediction cache (default: .cache/cogmodel)")
    args = parser.parse_args()

    problem_set = load_problems(args.problems)
    data = load_human_data(args.data, problem_set)
    wanted = set(data["problem"])
    problems = [p for p in problem_set.problems if p.id in wanted]
    preds = predict(
        problems, [preset(n) for n in PAPER_VARIANTS], n_jobs=args.jobs, cache_dir=args.cache_dir
    )
    result = paper_protocol(
        preds, data, args.samples, args.seed, participants=not args.no_participants
    )
    with pd.option_context("display.width", 200, "display.float_format", "{:.3f}".format):
        print(f"paper values: {PAPER_SOURCE}\n")
        print(result.table().to_string(index=False))
        print(f"\n{TEST_METHOD}\n")
        print(result.tests_table().to_string(index=False))


if __name__ == "__main__":
    main()
