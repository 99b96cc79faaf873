"""Where a cold prediction's geometry goes, program by program (issue 18, item 3).

    python benchmarks/bench_programs.py [--problem ID ...] [--variant NAME ...] [--cold-cpu S]

Runs ``cogmodel predict`` on an empty cache in this process, one job (default: problems 7 and
11, variant ``full``, whose plans are all solutions), with the trajectory solver's calls counted
and timed: the wrappers call what they wrap and change nothing else. Prints the segments, the
initial guesses per segment (tried and feasible: each feasible one is polished, issue 15), the
convex programs solved in the SCP and in polishing, the seconds per program, Clarabel's own CPU
(its setup and solve, without our building and reducing of the data) and the least wall time
that much Clarabel needs on 2 cores: for all problems and variants, the floor under a cold
prediction against issue 18's 60 s target. With ``--cold-cpu S`` (the CPU seconds of a cold
prediction, e.g. ``bench_predict.py``'s), a sample's share of Clarabel is applied to that run
instead. Cutting the rest (our Python and numpy) cannot go below the floor; only fewer or
smaller programs can.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any

import clarabel

from cogmodel.cli import main as cogmodel_main
from cogmodel.geometry import qp
from cogmodel.geometry.trajectory import program, scp

TARGET_S = 60.0
CORES = 2


class Tally:
    """What the wrappers saw."""

    def __init__(self) -> None:
        self.programs: Counter[str] = Counter()  # phase -> programs solved
        self.tried = 0  # initial guesses run through the SCP, in all
        self.feasible = 0  # of which feasible (each then polished)
        self.segments: list[tuple[int, int]] = []  # per segment: (tried, feasible)
        self.setup = 0.0  # Clarabel's CPU seconds building its solver (equilibration, KKT) ...
        self.solve = 0.0  # ... and solving
        self.phase = "other"


TALLY = Tally()


class _TimedSolver:
    """Clarabel's solver, its construction and solve timed."""

    def __init__(self, *args: Any) -> None:
        t0 = time.process_time()
        self._solver = clarabel.DefaultSolver(*args)
        TALLY.setup += time.process_time() - t0

    def solve(self) -> Any:
        t0 = time.process_time()
        try:
            return self._solver.solve()
        finally:
            TALLY.solve += time.process_time() - t0


class _TimedClarabel:
    """The clarabel module as ``qp`` sees it, with the timed solver."""

    DefaultSolver = _TimedSolver

    def __getattr__(self, name: str) -> Any:
        return getattr(clarabel, name)


def _in_phase(fn: Callable, phase: str) -> Callable:
    """``fn`` with the programs it solves counted under ``phase``."""

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        outer, TALLY.phase = TALLY.phase, phase
        try:
            return fn(*args, **kwargs)
        finally:
            TALLY.phase = outer

    return wrapper


def instrument() -> None:
    """Count programs by phase and guesses per segment, and time Clarabel."""
    solve, scp_run, segment = program.Program.solve, scp._scp, scp.solve_segment.__wrapped__

    def counted_solve(self: program.Program) -> str:
        TALLY.programs[TALLY.phase] += 1
        return solve(self)

    def counted_scp(*args: Any) -> tuple:
        out = _in_phase(scp_run, "scp")(*args)
        TALLY.tried += 1
        TALLY.feasible += bool(out[0])
        return out

    def counted_segment(spec: Any) -> Any:
        tried, feasible = TALLY.tried, TALLY.feasible
        try:
            return segment(spec)
        finally:
            TALLY.segments.append((TALLY.tried - tried, TALLY.feasible - feasible))

    program.Program.solve = counted_solve
    qp.clarabel = _TimedClarabel()
    scp._scp = counted_scp
    scp._polish = _in_phase(scp._polish, "polishing")
    # segment_solver calls the module's solve_segment: keep its in-process cache
    scp.solve_segment = lru_cache(maxsize=8192)(counted_segment)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", action="append", default=[])
    parser.add_argument("--variant", action="append", default=[])
    parser.add_argument("--cold-cpu", type=float, help="CPU seconds of a cold prediction")
    opts = parser.parse_args()
    problems = opts.problem or ["7", "11"]
    variants = opts.variant or ["full"]
    instrument()
    with tempfile.TemporaryDirectory(prefix="bench-programs-") as root:
        args = ["predict", "--variants", *variants, "--jobs", "1", "--quiet"]
        for p in problems:
            args += ["--problem", p]
        args += ["--cache-dir", str(Path(root) / "cache"), "--out", str(Path(root) / "out")]
        t0, c0 = time.perf_counter(), time.process_time()
        status = cogmodel_main(args)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if status:
        raise SystemExit(status)
    segments = len(TALLY.segments)
    tried = [t for t, _ in TALLY.segments]
    feasible = [f for _, f in TALLY.segments]
    n_scp, n_polish = TALLY.programs["scp"], TALLY.programs["polishing"]
    n = n_scp + n_polish
    clarabel_s = TALLY.setup + TALLY.solve
    print(f"problems {problems}, variants {variants}: cold, one job, this process")
    print(f"wall {wall:.1f} s, CPU {cpu:.1f} s")
    print(
        f"segments solved: {segments}; initial guesses per segment: mean "
        f"{statistics.mean(tried):.2f} tried, {statistics.mean(feasible):.2f} feasible (each "
        "polished); "
        f"{sum(f == 0 for f in feasible)} segments with none"
    )
    print(
        f"programs: {n} ({n / segments:.1f} per segment): SCP {n_scp}, polishing {n_polish} "
        f"({n_polish / n:.0%})"
    )
    print(
        f"per program: {cpu / n * 1000:.1f} ms of CPU all in, of which Clarabel "
        f"{clarabel_s / n * 1000:.1f} ms (setup {TALLY.setup / n * 1000:.1f}, solve "
        f"{TALLY.solve / n * 1000:.1f})"
    )
    share = clarabel_s / cpu
    print(
        f"Clarabel's CPU: {clarabel_s:.1f} s, {share:.0%} of the CPU: this work needs at least "
        f"{clarabel_s / CORES:.0f} s wall on {CORES} cores in Clarabel alone"
    )
    if opts.cold_cpu:
        floor = share * opts.cold_cpu / CORES
        print(
            f"TARGET floor of a cold prediction from Clarabel alone: {floor:.0f} s wall on "
            f"{CORES} cores ({share:.0%} of {opts.cold_cpu:.0f} s CPU)   (target <= "
            f"{TARGET_S:g} s: {'within reach' if floor <= TARGET_S else 'out of reach'} "
            "without fewer or smaller programs)"
        )


if __name__ == "__main__":
    main()
