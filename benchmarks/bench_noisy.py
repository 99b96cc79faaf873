"""Cold prediction time of the noisy full models against the deterministic ones, side by side.

Runs ``cogmodel predict`` (as ``bench_predict.py`` does: a subprocess, its CPU time with the
workers') twice on fresh, empty caches: the deterministic pair ``full`` + ``full-efficient``,
then the noisy pair ``full-noisy`` + ``full-efficient-noisy`` (same plans and geometry; every
configuration judged by P(stable) under the default :class:`cogmodel.physics.Perception`).
Target (issue 15): the noisy pair costs at most 2x the deterministic pair's cold time.

Then, from the two runs' outcomes (read back from the filled caches): how many samples a
configuration's P(stable) drew on average (over every configuration of every plan, so shared
prefixes count once per plan), how many plans change survival under the noise, and P(one hand)
at beta = 1 of problems 4, 5 and 14 for each variant.

Run: ``python benchmarks/bench_noisy.py [--problem ID ...] [--jobs N] [--parallel]`` (default:
every problem, 1 job, so CPU time is the cost of the work alone; ``--parallel`` runs the two
predictions at once, which changes the wall time, not the work).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from bench_predict import predict

from cogmodel.model.predict import run_model
from cogmodel.scene import load_problems
from cogmodel.variants import PRESETS

DETERMINISTIC = ("full", "full-efficient")
NOISY = ("full-noisy", "full-efficient-noisy")
SHOWN = (4, 5, 14)


def cold(names: tuple[str, ...], problems: list[int], jobs: int, root: Path) -> tuple[Path, float]:
    cache = root / ("cache-" + names[0])
    args = ["--variants", *names, "--jobs", str(jobs)]
    args += [a for p in problems for a in ("--problem", str(p))]
    run = predict(args, cache, root / ("out-" + names[0]))
    print(f"{' + '.join(names)}: cold {run.wall:.1f} s wall, {run.cpu:.1f} s CPU")
    return cache, run.cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", action="append", type=int, metavar="ID")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument(
        "--parallel", action="store_true", help="run the two predictions at once (same CPU times)"
    )
    args = ap.parse_args()
    problem_set = load_problems()
    ids = args.problem or [p.id for p in problem_set.problems]
    problems = [problem_set.problem(i) for i in ids]
    print(f"problems: {'all 34' if len(ids) == 34 else ids}; load {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        with ThreadPoolExecutor(2 if args.parallel else 1) as pool:
            runs = [
                pool.submit(cold, names, ids, args.jobs, root) for names in (DETERMINISTIC, NOISY)
            ]
            (det_cache, det_cpu), (noisy_cache, noisy_cpu) = [r.result() for r in runs]
        print(f"noisy / deterministic CPU time: {noisy_cpu / det_cpu:.2f}x (target <= 2x)")

        det = run_model(problems, [PRESETS[n] for n in DETERMINISTIC], cache_dir=det_cache)
        noisy = run_model(problems, [PRESETS[n] for n in NOISY], cache_dir=noisy_cache)
    samples, changed, total = [], 0, 0
    for d_name, n_name in zip(DETERMINISTIC, NOISY, strict=True):
        dv, nv = det.variant(d_name), noisy.variant(n_name)
        for i in ids:
            d_out = det.outcomes[i][dv.plan_set, dv.execution]
            n_out = noisy.outcomes[i][nv.plan_set, nv.execution]
            for a, b in zip(d_out, n_out, strict=True):
                total += 1
                changed += a.survived != b.survived
                samples += [c.n for c in b.perceived or ()]
    print(f"samples per configuration: mean {sum(samples) / len(samples):.2f} over {len(samples)}")
    print(f"plans whose survival changes under the noise: {changed} of {total}")
    shown = [i for i in SHOWN if i in ids]
    for name in DETERMINISTIC + NOISY:
        run = det if name in DETERMINISTIC else noisy
        vp = run.predictions[name]
        p = vp.p_one(1.0)[0]
        cells = [
            f"{i}: {p[vp.problems.index(i)]:.3f}" if i in vp.problems else f"{i}: -" for i in shown
        ]
        print(f"P(one hand), beta 1, {name}: " + ", ".join(cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
