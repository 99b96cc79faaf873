"""Whether the effort and noisy variants' outputs move with the BLAS kernel or a 1e-9 m shift.

Runs the ``effort`` variant (issue 15) and ``full-efficient-noisy`` (its P(stable) is a Monte
Carlo estimate, whose samples must not be drawn anew on another CPU) on problems 7, 18, 23 and
26 cold (each run on a fresh, empty cache), each in its own subprocess: ``cogmodel predict``
under the native OpenBLAS kernel and under ``OPENBLAS_CORETYPE=SandyBridge`` and ``Prescott``,
and (this script's ``--shifted`` mode) natively with every block of every problem's scenes
moved by 1e-9 m in x and in z. Each run's ``solutions.csv`` is compared with the native one's:
``survived``, ``mirrored``, ``f``, ``recoverable_falls`` and ``p_stable`` must be identical in
every row, and each plan's effort (rows with an effort in both runs) within 1 % on at least
99 % of the plans and within 5 % on all.
Prints, per run, its CPU time (the command's, user + system), the rows whose verdicts differ,
the share of plans over 1e-6, 1e-3, 1 % and 5 % relative effort difference and the largest;
exits 1 if a bound fails.

Run: ``python benchmarks/bench_blas.py [--problem ID ...] [--parallel N]`` (default: the four
problems, the runs one after the other; ``--parallel 2`` runs two at once, which changes
nothing but the wall time). The slow test ``tests/test_reproducibility.py`` runs it.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from cogmodel.scene import Pose, Problem, Scene, load_problems

PROBLEMS = (7, 18, 23, 26)
VARIANTS = ("effort", "full-efficient-noisy")
#: The runs compared with the native one: their name and environment overrides.
KERNELS = ("SandyBridge", "Prescott")
SHIFT = 1e-9  # m
VERDICTS = ("survived", "mirrored", "f", "recoverable_falls", "p_stable")
#: The issue's bounds: effort within NEAR of the native run's on SHARE of the plans, within FAR
#: on all.
NEAR, SHARE, FAR = 0.01, 0.99, 0.05


def shifted(scene: Scene) -> Scene:
    """The scene with every block moved by SHIFT in x and in z."""
    poses = {b.name: Pose(b.pose.x + SHIFT, b.pose.z + SHIFT, b.pose.angle) for b in scene.blocks}
    return scene.with_poses(poses)


def run_shifted(problems: list[int], cache: Path, out: Path) -> None:
    """The ``--shifted`` mode: what ``cogmodel predict`` writes, for the shifted problems."""
    from cogmodel.model.predict import run_model
    from cogmodel.report.tables import write_run_tables
    from cogmodel.variants import PRESETS

    problem_set = load_problems()
    moved: list[Problem] = [
        replace(p, initial=shifted(p.initial), target=shifted(p.target))
        for p in (problem_set.problem(i) for i in problems)
    ]
    result = run_model(moved, [PRESETS[v] for v in VARIANTS], cache_dir=cache)
    out.mkdir(parents=True)
    write_run_tables(result, out, {v: [1.0] for v in VARIANTS})


def command(name: str, problems: list[int], cache: Path, out: Path) -> list[str]:
    if name == "shifted":
        script = [sys.executable, __file__, "--shifted"]
        return [*script, *[str(i) for i in problems], "--cache-dir", str(cache), "--out", str(out)]
    args = [sys.executable, "-m", "cogmodel", "predict", "--variants", *VARIANTS, "--quiet"]
    args += [a for i in problems for a in ("--problem", str(i))]
    return [*args, "--jobs", "1", "--cache-dir", str(cache), "--out", str(out)]


def run_all(problems: list[int], root: Path, parallel: int) -> dict[str, tuple[Path, float]]:
    """Every run, ``parallel`` at a time: its solutions.csv and CPU seconds."""
    names = ["native", *KERNELS, "shifted"]
    pending = list(names)
    running: dict[int, tuple[str, subprocess.Popen]] = {}  # by pid: reaped by os.wait4
    done: dict[str, tuple[Path, float]] = {}
    while pending or running:
        while pending and len(running) < parallel:
            name = pending.pop(0)
            env = dict(os.environ)
            env.pop("OPENBLAS_CORETYPE", None)
            if name in KERNELS:
                env["OPENBLAS_CORETYPE"] = name
            cmd = command(name, problems, root / f"cache-{name}", root / f"out-{name}")
            with (root / f"stderr-{name}").open("w") as err:
                proc = subprocess.Popen(cmd, env=env, stderr=err)
            running[proc.pid] = (name, proc)
        pid, status, usage = os.wait4(-1, 0)
        if pid not in running:
            continue
        name, proc = running.pop(pid)
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            sys.exit(f"run {name} failed:\n{(root / f'stderr-{name}').read_text()}")
        done[name] = (root / f"out-{name}" / "solutions.csv", usage.ru_utime + usage.ru_stime)
    return done


def rows(path: Path) -> dict[tuple[str, str, str], dict[str, str]]:
    with path.open() as f:
        return {(r["variant"], r["problem"], r["solution"]): r for r in csv.DictReader(f)}


def compare(name: str, base: dict, other: dict) -> bool:
    """Print how ``other`` differs from ``base``; whether it keeps the bounds."""
    if base.keys() != other.keys():
        print(f"{name}: other plans than the native run's ({len(other)} rows, {len(base)})")
        return False
    flips = [(k, c) for k, r in base.items() for c in VERDICTS if r[c] != other[k][c]]
    diffs = []
    for k, r in base.items():
        if r["effort"] and other[k]["effort"]:
            a, b = float(r["effort"]), float(other[k]["effort"])
            diffs.append((abs(a - b) / a, k))
    n = len(diffs)
    shares = ", ".join(f"> {t:g}: {sum(d > t for d, _ in diffs)}" for t in (1e-6, 1e-3, NEAR, FAR))
    worst = max(diffs, default=(0.0, None))
    near = sum(d <= NEAR for d, _ in diffs) / max(n, 1)
    ok = not flips and near >= SHARE and worst[0] <= FAR
    print(
        f"{name}: {len(flips)} verdicts differ; effort of {n} plans: {shares}; "
        f"within {NEAR:.0%}: {near:.1%}; largest {worst[0]:.2%} (variant, problem, plan "
        f"{worst[1]})"
        f" -> {'ok' if ok else 'FAILS'}"
    )
    for (variant, problem, plan), column in flips:
        r, o = base[variant, problem, plan], other[variant, problem, plan]
        print(f"  {variant} problem {problem} plan {plan}: {column} {r[column]} -> {o[column]}")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", action="append", type=int, metavar="ID")
    ap.add_argument("--parallel", type=int, default=1)
    ap.add_argument("--shifted", nargs="+", type=int, metavar="ID", help=argparse.SUPPRESS)
    ap.add_argument("--cache-dir", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.shifted:
        run_shifted(args.shifted, args.cache_dir, args.out)
        return 0
    problems = args.problem or list(PROBLEMS)
    print(
        f"variants {', '.join(VARIANTS)}, problems {problems}, cold; load {os.getloadavg()[0]:.1f}"
    )
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        runs = run_all(problems, Path(tmp), args.parallel)
        for name, (_, cpu) in runs.items():
            print(f"{name}: {cpu:.1f} s CPU")
        base = rows(runs["native"][0])
        ok = all([compare(n, base, rows(runs[n][0])) for n in [*KERNELS, "shifted"]])
    print(f"{time.perf_counter() - t0:.0f} s wall; load {os.getloadavg()[0]:.1f}")
    print("reproducible within the bounds" if ok else "NOT reproducible within the bounds")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
