"""The warm loop (issue 18): warm `cogmodel reproduce` against its target, and where time goes.

    python benchmarks/bench_warm.py [--runs K] [--no-stages]

Warm means every prediction is in the cache (one untimed run fills it if need be), and so are
the fits, which the analysis caches by content too (the untimed run fills them): the run loads
them, runs the paper protocol and writes the report and its figures. Prints the median wall and
CPU seconds of K runs against the target (<= 10 s wall on 2 cores) with the load average (other
work on the machine stretches wall time); then the same with the fits computed, each run with
a seed of its own (every preset x 2 experiments fitted with a lapse, profile-likelihood
intervals, the fits without one, leave-one-problem-out cross-validation, 10,000 bootstrap
resamples); then the CPU seconds of each stage of the analysis on the same predictions. For a
ratio against another version, time both versions' commands in turn, pair by pair (e.g. with
`/usr/bin/time -v`), and take the median of the pairs' ratios.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict

import numpy as np

from cogmodel.fitting import (
    cross_validate,
    draw,
    experiments,
    fit,
    make_spec,
    paper_protocol,
    profile_interval,
    refit,
)
from cogmodel.fitting.blas import one_blas_thread
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.model.variants import PRESETS, preset
from cogmodel.scene import load_problems
from cogmodel.variants import run_model

TARGET_S = 10.0


def warm_reproduce(runs: int) -> None:
    """Median wall and CPU seconds of ``runs`` warm ``cogmodel reproduce`` runs, then of as many
    with the fits computed (a new seed each run: the fit cache misses, the predictions hit)."""
    with tempfile.TemporaryDirectory(prefix="bench-reproduce-") as out:
        cmd = [sys.executable, "-m", "cogmodel", "reproduce", "--out", out, "--no-progress"]
        subprocess.run(cmd, check=True, capture_output=True)  # fills the cache if it is cold
        load = os.getloadavg()[0]
        wall, cpu = _timed([cmd] * runs)
        print(
            f"warm cogmodel reproduce (10,000 samples), {runs} run(s): median {wall:.1f} s wall, "
            f"{cpu:.1f} s CPU; load average {load:.1f} on {os.cpu_count()} cores   "
            f"(target <= {TARGET_S:g} s wall: {'met' if wall <= TARGET_S else 'NOT met'})"
        )
        seeds = [[*cmd, "--seed", str(time.time_ns() + k)] for k in range(runs)]
        wall, cpu = _timed(seeds)
        print(
            f"  the same with the fits computed (predictions cached): median {wall:.1f} s wall, "
            f"{cpu:.1f} s CPU; load average {os.getloadavg()[0]:.1f}"
        )


def _timed(cmds: list[list[str]]) -> tuple[float, float]:
    """Median wall and CPU (user + system) seconds of the commands, run one after another."""
    walls, cpus = [], []
    for cmd in cmds:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    return float(np.median(walls)), float(np.median(cpus))


@one_blas_thread()
def stages() -> None:
    """CPU seconds per stage of the analysis, summed over variants and experiments (one BLAS
    thread, as :func:`~cogmodel.fitting.analyse` runs them)."""
    problem_set = load_problems()
    data = load_human_data(DEFAULT_DATA, problem_set)
    wanted = set(data["problem"])
    problems = [p for p in problem_set.problems if p.id in wanted]
    predictions = run_model(problems, [preset(n) for n in PRESETS]).predictions
    exps = experiments(data)
    samples = draw(exps, n_samples=10_000, seed=0)
    spent: dict[str, float] = defaultdict(float)

    def timed(stage: str, fn, *args, **kwargs):
        start = time.process_time()
        out = fn(*args, **kwargs)
        spent[stage] += time.process_time() - start
        return out

    for p in predictions.values():
        for obs in exps.values():
            spec = timed("grid (coefficients on the start grid)", make_spec, p, obs, fit_lapse=True)
            timed("grid (coefficients on the start grid)", spec.grid_loglik_obs)
            f = timed("fit with lapse (statsmodels)", fit, spec, intervals=False)
            for n in ("beta", "lapse"):
                timed("profile-likelihood intervals", profile_interval, spec, f, n)
            timed("cross-validation", cross_validate, spec)
            timed("bootstrap refits", refit, spec, samples)
            plain = make_spec(p.with_lapse(0.0), obs, fit_lapse=False)
            timed("fit and cross-validation without lapse", fit, plain, intervals=False)
            timed("fit and cross-validation without lapse", cross_validate, plain)
    timed("paper protocol", paper_protocol, predictions, data, samples=samples)
    print(f"analysis stages, CPU seconds ({len(predictions)} variants x {len(exps)} experiments):")
    for stage, s in sorted(spent.items(), key=lambda kv: -kv[1]):
        print(f"  {stage:<42} {s:6.2f} s")
    print(f"  {'total':<42} {sum(spent.values()):6.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="timed warm runs (0: none)")
    parser.add_argument("--no-stages", action="store_true", help="skip the per-stage CPU figures")
    args = parser.parse_args()
    if args.runs:
        warm_reproduce(args.runs)
    if not args.no_stages:
        stages()


if __name__ == "__main__":
    main()
