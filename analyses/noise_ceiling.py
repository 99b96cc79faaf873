"""The noise ceiling of each experiment: the highest r any model could reach with its data.

    python analyses/noise_ceiling.py [--data FILE] [--problems FILE] [--seed 0]

Prints each experiment's ceiling, reliability and method (binomial sampling variance for shares
of N people, split-half with Spearman-Brown when the file has one row per participant, the
Bhatia-Davis lower bound for mean ratings without single ratings; see cogmodel.fitting.ceiling).
"""

from __future__ import annotations

import argparse

from cogmodel.fitting import experiments
from cogmodel.fitting.ceiling import noise_ceiling
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.scene import DEFAULT_PROBLEMS, load_problems


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", default=str(DEFAULT_PROBLEMS))
    parser.add_argument("--data", default=str(DEFAULT_DATA))
    parser.add_argument("--seed", type=int, default=0, help="seed of the split-half splits")
    args = parser.parse_args()
    data = load_human_data(args.data, load_problems(args.problems))
    for name, obs in experiments(data).items():
        c = noise_ceiling(obs, seed=args.seed)
        bound = ">= " if c.lower_bound else ""
        print(
            f"{name:<10} {obs.n_problems} problems, n = {int(obs.n.max())}: ceiling r {bound}"
            f"{c.r:.3f} (reliability {c.reliability:.3f}); {c.method}: {c.description}"
        )


if __name__ == "__main__":
    main()
