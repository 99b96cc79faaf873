"""Cold and warm time of ``cogmodel predict`` for the paper's problems and all variants.

Cold: a fresh, empty cache directory; warm: the same command again on the filled cache. Both
run the real command in a subprocess (imports included), with ``--jobs`` processes, on this
machine; wall and CPU time and the peak memory of the largest process are printed, with the
load average (other work on the machine stretches wall time). Every target is printed on a
line starting ``TARGET`` with its measured value: cold at most 60 s wall on 2 cores and at most
400 MB per worker (issue 18; issue 5 had 3 minutes), warm at most 10 s, for all 34 problems
and all variants; with a subset (``--problem``) the figures are the subset's.

Also printed, from the cold run's ``solutions.csv``: per problem, the plans and geometric work
(distinct prefix-tree nodes), and the mean effort per timestamp of the surviving plans under
DART -- the figure :data:`cogmodel.model.costs.EFFORT_UNIT` is set from.

Scheduling (issue 18): the task plan (problems cut by shared move prefix, handed out largest
first with the workers kept on different problems while they can be) with
its largest task's share of the estimated work (target <= 5%); ``--pairs K`` (default 1) cold
runs with ``--jobs 1`` and with ``--jobs N`` in turn, and the median of the pairs' wall-time
ratios (target speed-up >= 1.7 with 2 jobs on 2 cores); with ``--time-tasks``, every task timed
alone in this process on a cold cache: the largest task's measured share of the work and the
critical path (the largest task's seconds: no number of workers finishes sooner).

Run: ``python benchmarks/bench_predict.py [--problem ID ...] [--variant NAME ...] [--jobs N]
[--pairs K] [--time-tasks]`` (default: every problem, every preset, 2 jobs, one pair).
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Run:
    """One ``cogmodel predict`` run: wall and CPU seconds (the command and its workers, user +
    system) and the peak resident memory of its largest single process (MB)."""

    wall: float
    cpu: float
    peak_mb: float


def predict(args: list[str], cache: Path, out: Path) -> Run:
    """Run the command (its own figures, from the kernel's accounting of that one child and the
    workers it waited for)."""
    cmd = [sys.executable, "-m", "cogmodel", "predict", *args]
    cmd += ["--cache-dir", str(cache), "--out", str(out)]
    with tempfile.TemporaryFile("w+") as stdout, tempfile.TemporaryFile("w+") as stderr:
        t0 = time.perf_counter()
        child = subprocess.Popen(cmd, stdout=stdout, stderr=stderr, text=True)
        _, status, usage = os.wait4(child.pid, 0)
        seconds = time.perf_counter() - t0
        child.returncode = os.waitstatus_to_exitcode(status)
        stdout.seek(0)
        stderr.seek(0)
        if child.returncode != 0:
            sys.exit(f"cogmodel predict failed ({child.returncode}):\n{stderr.read()}")
        print(stdout.read().rstrip())
    return Run(seconds, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024)


def summarise(solutions: Path) -> None:
    with solutions.open() as f:
        rows = list(csv.DictReader(f))
    plans: dict[tuple[str, str], int] = defaultdict(int)
    alive: dict[tuple[str, str], int] = defaultdict(int)
    per_t = []
    for r in rows:
        key = (r["problem"], r["variant"])
        plans[key] += 1
        alive[key] += r["survived"] == "True"
        if r["variant"] == "full-efficient" and r["survived"] == "True" and r["effort"]:
            per_t.append(float(r["effort"]) / int(r["s"]))
    variants = sorted({v for _, v in plans})
    print("\nsurviving / planned solutions per problem and variant")
    print("problem " + " ".join(f"{v[:14]:>14}" for v in variants))
    for p in sorted({p for p, _ in plans}, key=int):
        cells = [
            f"{alive[p, v]:>6}/{plans[p, v]:<7}" if (p, v) in plans else " " * 14 for v in variants
        ]
        print(f"{p:>7} " + " ".join(cells))
    if per_t:
        mean = sum(per_t) / len(per_t)
        print(
            f"\nmean effort per timestamp, surviving full-efficient plans: {mean:.4f} J s "
            f"(n = {len(per_t)})"
        )


def task_plan(problem_ids: list[str], variant_names: list[str], time_tasks: bool) -> None:
    """The scheduler's tasks: their number and largest share, estimated and (timed) measured."""
    from cogmodel.cache import Cache
    from cogmodel.model.predict import plan_tasks, schedule, task_outcomes
    from cogmodel.model.variants import PRESETS
    from cogmodel.scene import load_problems

    problem_set = load_problems()
    problems = [problem_set.problem(int(i)) for i in problem_ids] or list(problem_set.problems)
    variants = [PRESETS[n] for n in variant_names] or list(PRESETS.values())
    needs = tuple(dict.fromkeys((v.plan_set, v.execution) for v in variants))
    t0 = time.perf_counter()
    solutions = {
        (p.id, ps): ps.solve(p) for p in problems for ps in dict.fromkeys(ps for ps, _ in needs)
    }
    tasks = plan_tasks(problems, solutions)
    planned = time.perf_counter() - t0
    work = sum(t.work for t in tasks)
    big = tasks[0]
    print(
        f"\ntask plan: {len(tasks)} tasks from {len(problems)} problems in {planned:.2f} s "
        f"(symbolic stage included)\nTARGET largest task, estimated: problem {big.problem.id}, "
        f"{big.work} of {work} steps = {100 * big.work / work:.1f}% of the work   (target <= 5%)"
    )
    if not time_tasks:
        print("TARGET largest task, measured: not measured (run with --time-tasks)")
        return
    with tempfile.TemporaryDirectory(prefix="bench-tasks-") as tmp:
        cache = Cache(Path(tmp))
        seconds = []
        for t in tasks:
            start = time.process_time()
            task_outcomes(t.problem, needs, t.plans, cache)
            seconds.append(time.process_time() - start)
    total = sum(seconds)
    worst = max(range(len(tasks)), key=seconds.__getitem__)
    print(
        f"TARGET largest task, measured (CPU s, cold, serial): problem {tasks[worst].problem.id},"
        f" {seconds[worst]:.1f} s of {total:.1f} s = {100 * seconds[worst] / total:.1f}% "
        f"(target <= 5%); critical path {seconds[worst]:.1f} s, so at most "
        f"{total / seconds[worst]:.0f} workers can be kept busy"
    )
    position = {id(t): k for k, t in enumerate(tasks)}
    for workers in (2, 4, 16):
        order = [seconds[position[id(t)]] for t in schedule(tasks, workers)]
        span = makespan(order, workers)
        print(
            f"  these times dealt in the scheduler's order to {workers:>2} workers: the last "
            f"ends at {span:.1f} s, a speed-up of {total / span:.2f} (the machine's load aside)"
        )


def makespan(seconds: list[float], workers: int) -> float:
    """When the last of ``workers`` finishes, each taking the next task (in the order given)
    as soon as it is free."""
    free = [0.0] * workers
    for s in seconds:
        free[free.index(min(free))] += s
    return max(free)


def paired_speedup(args: list[str], jobs: str, pairs: int, root: Path) -> tuple[Run, Path]:
    """Cold runs with --jobs 1 and --jobs N in turn; the median of the pairs' wall ratios
    printed, the last --jobs N run and its cache returned (the cold run of the figures)."""
    ratios = []
    for k in range(pairs):
        one = predict([*args, "--jobs", "1"], root / f"pair{k}-1", root / "out")
        many = predict([*args, "--jobs", jobs], root / f"pair{k}-n", root / "out")
        ratios.append(one.wall / many.wall)
        print(
            f"pair {k + 1}: --jobs 1 {one.wall:.1f} s wall ({one.cpu:.1f} s CPU), "
            f"--jobs {jobs} {many.wall:.1f} s wall ({many.cpu:.1f} s CPU, "
            f"{many.cpu / one.cpu:.2f} of --jobs 1's), speed-up {ratios[-1]:.2f}"
        )
    ratios.sort()
    print(
        f"TARGET cold speed-up --jobs {jobs} vs --jobs 1: median {ratios[len(ratios) // 2]:.2f} "
        f"over {pairs} pair(s), range {ratios[0]:.2f}-{ratios[-1]:.2f}   (target >= 1.7, "
        f"issue 18)"
    )
    return many, root / f"pair{pairs - 1}-n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", action="append", default=[])
    parser.add_argument("--variant", action="append", default=[])
    parser.add_argument("--jobs", default="2")
    parser.add_argument("--pairs", type=int, default=1, help="cold --jobs 1 / --jobs N pairs")
    parser.add_argument("--time-tasks", action="store_true", help="time every task alone")
    opts = parser.parse_args()
    scope: list[str] = []
    for p in opts.problem:
        scope += ["--problem", p]
    if opts.variant:
        scope += ["--variants", *opts.variant]
    args = ["--jobs", opts.jobs, *scope]
    root = Path(tempfile.mkdtemp(prefix="bench-predict-"))
    load = os.getloadavg()
    print(f"load average before the runs: {load[0]:.1f} on {os.cpu_count()} cores")
    task_plan(opts.problem, opts.variant, opts.time_tasks)
    try:
        if opts.pairs:
            cold, cache = paired_speedup(scope, opts.jobs, opts.pairs, root)
        else:
            print("TARGET cold speed-up: not measured (--pairs 0)")
            cache = root / "cache"
            cold = predict(args, cache, root / "out")
        warm = predict(args, cache, root / "out")
        summarise(root / "out" / "solutions.csv")
        n_entries = sum(1 for _ in cache.rglob("*.pkl"))
        whole = not opts.problem and not opts.variant
        what = f"problems {opts.problem or 'all'}, variants {opts.variant or 'all'}"
        print(f"\n{what}, --jobs {opts.jobs}")
        print(f"load average before the runs: {load[0]:.1f} on {os.cpu_count()} cores")
        scope_note = "" if whole else " (this run: a subset; the targets are for all of them)"
        print(
            f"TARGET cold: {cold.wall:7.1f} s wall, {cold.cpu:7.1f} s CPU   (target <= 60 s "
            f"wall on 2 cores, all 34 problems and variants, issue 18{scope_note})"
        )
        print(
            f"TARGET peak memory of the largest process (cold): {cold.peak_mb:.0f} MB   "
            f"(target <= 400 MB per worker, issue 18)"
        )
        print(f"TARGET warm: {warm.wall:7.1f} s wall, {warm.cpu:7.1f} s CPU   (target <= 10 s)")
        print(f"cache entries: {n_entries}")
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
