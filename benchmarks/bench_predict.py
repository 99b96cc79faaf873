"""Cold and warm time of ``cogmodel predict`` for the paper's problems and all variants.

Cold: a fresh, empty cache directory; warm: the same command again on the filled cache. Both
run the real command in a subprocess (imports included), with ``--jobs`` processes, on this
machine; wall and CPU time are printed, with the load average (other work on the machine
stretches wall time). Targets (issue 5): cold at most 3 minutes, warm at most 10 s, for all 34
problems and all variants on 2 cores.

Also printed, from the cold run's ``solutions.csv``: per problem, the plans and geometric work
(distinct prefix-tree nodes), and the mean effort per timestamp of the surviving plans under
DART -- the figure :data:`cogmodel.model.costs.EFFORT_UNIT` is set from.

Run: ``python benchmarks/bench_predict.py [--problem ID ...] [--variant NAME ...] [--jobs N]``
(default: every problem, every preset, 2 jobs).
"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path


def predict(args: list[str], cache: Path, out: Path) -> tuple[float, float]:
    """Wall time and CPU time (the command and its workers, user + system) in seconds."""
    cmd = [sys.executable, "-m", "cogmodel", "predict", *args]
    cmd += ["--cache-dir", str(cache), "--out", str(out)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    if done.returncode != 0:
        sys.exit(f"cogmodel predict failed ({done.returncode}):\n{done.stderr}")
    print(done.stdout.rstrip())
    return seconds, cpu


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", action="append", default=[])
    parser.add_argument("--variant", action="append", default=[])
    parser.add_argument("--jobs", default="2")
    opts = parser.parse_args()
    args = ["--jobs", opts.jobs]
    for p in opts.problem:
        args += ["--problem", p]
    for v in opts.variant:
        args += ["--variant", v]
    root = Path(tempfile.mkdtemp(prefix="bench-predict-"))
    load = os.getloadavg()
    try:
        cold = predict(args, root / "cache", root / "out")
        warm = predict(args, root / "cache", root / "out")
        summarise(root / "out" / "solutions.csv")
        n_entries = sum(1 for _ in (root / "cache").rglob("*.pkl"))
        scope = f"problems {opts.problem or 'all'}, variants {opts.variant or 'all'}"
        print(f"\n{scope}, --jobs {opts.jobs}")
        print(f"load average before the runs: {load[0]:.1f} on {os.cpu_count()} cores")
        print(
            f"cold: {cold[0]:7.1f} s wall, {cold[1]:7.1f} s CPU   (target <= 180 s, all problems)"
        )
        print(f"warm: {warm[0]:7.1f} s wall, {warm[1]:7.1f} s CPU   (target <= 10 s)")
        print(f"cache entries: {n_entries}")
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
