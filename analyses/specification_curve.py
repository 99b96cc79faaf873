"""The specification curve of the paper's claims: in how many specifications does each hold?

    PYTHONPATH=$PWD python analyses/specification_curve.py [--quick] [--only CHOICE=A,B]
        [--samples 1000] [--seed 0] [--jobs N] [--out DIR] [--problems FILE] [--data FILE]

Runs the grid of :mod:`cogmodel.multiverse` (the paper's four variants under every combination of
Fix rule, plan-set bound, choice rule, temperature, lapse, physics and stability threshold) with
the options of `cogmodel multiverse`, and prints one sentence per claim and each claim's count
per option of the choices the run varied ("By choice"). It writes nothing unless
``--out`` is given; then it is `cogmodel multiverse` (specifications.csv, specifications.md and
fig_specifications.png in that folder).
"""

from __future__ import annotations

import argparse
import sys

from cogmodel.commands import multiverse as command


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    command.add_arguments(parser)
    args = parser.parse_args()
    if args.out:
        return command.run(args)
    problems, data, specs = command.grid(args)
    result = command.compute(args, problems, data, specs)
    print(f"{len(specs)} specifications, {args.samples} bootstrap samples, seed {args.seed}:")
    for sentence in result.sentences():
        print(f"  {sentence}")
    rows = result.by_choice()
    if rows:
        print("by choice (holds / specifications with the option):")
    for name, option, cells in rows:
        counts = "; ".join(f"{claim}: {k}/{n}" for claim, (k, n, _) in cells.items())
        print(f"  {name} = {option}: {counts}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
