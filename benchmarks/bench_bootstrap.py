"""Bootstrap refits: CPU seconds for 10,000 resamples, and agreement with full ML refits.

    python benchmarks/bench_bootstrap.py [--samples N] [--problems N] [--reference N]

On hand-made predictions (random solution sets, 34 problems by default) and data simulated at
beta = 1, prints the CPU time of the vectorised grid refit for binomial and beta likelihoods,
with participant resampling and with a fitted lapse; then refits ``--reference`` resamples one
by one with the full maximum-likelihood fit (statsmodels) and prints the per-sample speed-up and
how far the grid's beta and r are from the exact ones.

First the choice rules' P(one) of all problems at once against problem by problem (the fitting
calls it thousands of times). The whole warm ``cogmodel reproduce`` is timed by
``benchmarks/bench_warm.py``.
"""

from __future__ import annotations

import argparse
import time
import timeit

import numpy as np

from cogmodel.fitting import Observations, draw, fit, make_spec, refit
from cogmodel.variants import SolutionCosts, SumRule, VariantPredictions


def predictions(n_problems: int, seed: int = 0) -> VariantPredictions:
    rng = np.random.default_rng(seed)
    sols = []
    for i in range(1, n_problems + 1):
        k = int(rng.integers(2, 12))
        one = [True, False] + [bool(x) for x in rng.integers(0, 2, k - 2)]
        cost = rng.integers(2, 9, k) + 0.5 * rng.integers(0, 2, k)
        sols.append(SolutionCosts(i, tuple(one), tuple(float(c) for c in cost)))
    return VariantPredictions("bench", tuple(range(1, n_problems + 1)), tuple(sols), SumRule())


def datasets(vp: VariantPredictions, seed: int = 1) -> dict[str, Observations]:
    rng = np.random.default_rng(seed)
    p = vp.p_one(1.0)[0]
    ids = vp.problems
    lab = (rng.random((10, p.size)) < p).astype(float)
    pc = np.clip(p, 0.02, 0.98)
    ratings = rng.beta(pc * 40, (1 - pc) * 40)
    n = np.full(p.size, 10.0)
    return {
        "binomial": Observations("lab", "binomial", ids, lab.mean(0), n),
        "beta": Observations("online", "rating", ids, ratings, np.full(p.size, 40.0)),
        "binomial+participants": Observations("lab", "binomial", ids, lab.mean(0), n, lab),
    }


def cpu(fn):
    start = time.process_time()
    out = fn()
    return time.process_time() - start, out


def choice_speed(vp: VariantPredictions) -> None:
    """P(one) of all problems at once vs one problem at a time, at 1 and at 121 betas."""
    for n in (1, 121):
        betas = np.linspace(0.0, 3.0, n)
        fast = min(timeit.repeat(lambda b=betas: vp.p_one(b), number=20, repeat=3)) / 20
        slow = min(
            timeit.repeat(
                lambda b=betas: [vp.rule.p_one(s, b) for s in vp.solutions], number=5, repeat=3
            )
        )
        slow /= 5
        print(
            f"  p_one at {n:>3} beta(s): {1e3 * fast:7.3f} ms all problems at once, "
            f"{1e3 * slow:7.3f} ms problem by problem ({slow / fast:5.1f}x)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--problems", type=int, default=34)
    parser.add_argument("--reference", type=int, default=20)
    args = parser.parse_args()
    vp = predictions(args.problems)
    choice_speed(vp)
    data = datasets(vp)
    print(f"{args.problems} problems, {args.samples} resamples (CPU seconds)")
    cases = [(name, obs, False) for name, obs in data.items()]
    cases.append(("binomial+lapse", data["binomial"], True))
    for name, obs, lapse in cases:
        spec = make_spec(vp, obs, fit_lapse=lapse)
        t_grid, _ = cpu(lambda s=spec: s.grid_loglik_obs())
        samples = draw({obs.experiment: obs}, args.samples, seed=0)
        t_refit, boot = cpu(lambda s=spec, d=samples: refit(s, d))
        lo, hi = boot.ci()
        print(
            f"  {name:<24} grid {spec.grid_params.shape[0]:>6} points {t_grid:6.2f} s, "
            f"refit {t_refit:6.2f} s ({1e6 * t_refit / args.samples:7.1f} us/sample), "
            f"r CI [{lo:.3f}, {hi:.3f}]"
        )
    obs = data["binomial"]
    spec = make_spec(vp, obs)
    samples = draw({"lab": obs}, args.reference, seed=0)
    t_vec, boot = cpu(lambda: refit(spec, samples))
    betas, rs = [], []

    def exact() -> None:
        for s in range(args.reference):
            idx = np.repeat(np.arange(obs.n_problems), samples.weights[s].astype(int))
            again = Observations(
                "lab", "binomial", tuple(obs.problems[i] for i in idx), obs.value[idx], obs.n[idx]
            )
            f = fit(make_spec(vp, again))
            betas.append(f.beta)
            rs.append(f.r)

    t_ref, _ = cpu(exact)
    rel = np.abs(boot.beta - np.array(betas)) / np.maximum(np.array(betas), 1e-9)
    print(
        f"exact ML refit: {1e3 * t_ref / args.reference:.0f} ms/sample vs grid "
        f"{1e3 * t_vec / args.reference:.2f} ms/sample (incl. setup); over {args.reference} "
        f"samples, median |beta_grid / beta_ml - 1| = {np.median(rel):.3f}, "
        f"max |r_grid - r_ml| = {np.max(np.abs(boot.r - np.array(rs))):.4f}"
    )


if __name__ == "__main__":
    main()
