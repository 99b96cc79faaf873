"""Geometric solver benchmark: our SCP (cvxpy + Clarabel on DART) against rai's KOMO, per plan.

For the minimal one-hand and two-hand plans (the paper's efficient plan set) of the first
``N_PROBLEMS`` problems of ``problems/paper.toml`` (default 6; 34 is all of them, 63 plans):

* ours: ``execute(plan, problem)`` cold (the keyframe-IK and segment caches cleared), plus our
  program builds amortised: the programs are built once per process and structure (their
  fixed sparsity patterns), so the seconds that costs for the benchmark's plans (a first pass
  over them minus a cold second one) are spread over the plans of a full prediction (the
  paper's efficient plan set of all 34 problems, counted here) and that share is added to each
  plan's time;
* KOMO: the same problem (see ``komo_problem.py``: our keyframes and waypoints as targets and as
  the initialisation's knots, carried blocks as passengers, the same collision pairs and
  margins), timed from building the KOMO problem to the NLP solver's return (the rai Config,
  like our robot, is built before);
* one ruler: each trajectory is feasible if our own check (end and waypoint errors, collision
  violations, tilt, joint and velocity limits) finds nothing beyond 1 mm (1 mrad); only plans
  feasible for both are compared.

* ours, one start: the same, each segment solved from its first initial guess only (the model
  solves every guess and keeps the least effort, issue 15; KOMO is given one initialisation, so
  this column is the like-for-like speed, the first the model's cost);

The two solvers take turns on each plan, ``REPEATS`` times (fewer once KOMO has spent
``SLOW_PLAN`` seconds on it), and each one's fastest run counts (KOMO seeded alike in every
repeat, ``KOMO_SEED``); "own" is KOMO's own feasibility flag, beside our ruler's verdict.
Targets on the jointly feasible plans (reported, not tuned for): median ratio ours/KOMO <= 0.5,
worst <= 1.0.

Run: ``python benchmarks/bench_geometry.py [N_PROBLEMS]`` (needs the ``bench`` extra: robotic,
and Debian's liblapack3; without them it says so and exits 0).
"""

from __future__ import annotations

import itertools
import statistics
import sys
import time
from typing import NamedTuple

from cogmodel.geometry import execute
from cogmodel.geometry import ik as ik_module
from cogmodel.geometry import motion as motion_module
from cogmodel.geometry import trajectory as trajectory_module
from cogmodel.geometry.trajectory import scp as scp_module
from cogmodel.scene import load_problems
from cogmodel.variants import PlanSet

#: Each plan is solved this many times by each solver and the fastest run is reported (the
#: machine may be shared; the minimum is the least disturbed measurement of either).
REPEATS = 5
#: Seconds of KOMO runs on one plan after which it is not repeated further (at least once): a
#: plan KOMO spends a minute on would otherwise take the benchmark five.
SLOW_PLAN = 15.0
#: rai's random seed, set before each KOMO solve.
KOMO_SEED = 0
#: Targets on the jointly feasible plans (issue 18): median and worst ratio ours/KOMO.
TARGET_MEDIAN, TARGET_WORST = 0.5, 1.0


class Row(NamedTuple):
    """One plan's figures: ours (the model's cost: every start solved and polished), KOMO's,
    and ours with one start per segment (the same work as KOMO's one initialisation)."""

    problem: int
    hands: int
    makespan: int
    ok: bool  # ours feasible by our 1 mm ruler
    why: str
    ours_s: float
    komo_ok: bool  # KOMO feasible by the same ruler
    komo_own: bool  # KOMO's own feasibility flag
    komo_why: str
    komo_s: float
    one_ok: bool
    one_s: float
    ratio: float  # ours_s / komo_s on jointly feasible plans, else nan
    one_ratio: float  # one_s / komo_s likewise


def _cold() -> None:
    """Forget the solved segments and keyframe IK: the next plan is solved from scratch."""
    trajectory_module.solve_segment.cache_clear()
    ik_module._cached.cache_clear()


def ours(plan, problem) -> tuple[float, object]:
    """Cold wall time (s) of our solver on the plan, and its motion."""
    _cold()
    t0 = time.perf_counter()
    m = execute(plan, problem)
    return time.perf_counter() - t0, m


def ours_one_start(plan, problem, specs) -> tuple[float, bool]:
    """Cold wall time (s) of our solver with every segment solved from its first initial guess
    only (SCP and polishing), as KOMO is given one initialisation: the same work. The model
    solves every guess (the effort is the best over a fixed set of starts, issue 15), so this
    is not its cost but the solvers' like-for-like speed. Also whether it is feasible by our
    ruler (a first guess may fail where a later one succeeds)."""
    from komo_problem import judge

    every = scp_module.initial_guesses
    scp_module.initial_guesses = lambda spec, collisions: itertools.islice(
        every(spec, collisions), 1
    )
    try:
        seconds, motion = ours(plan, problem)
    finally:
        scp_module.initial_guesses = every
    return seconds, motion.feasible and judge(motion.trajectory, specs).feasible


def recorded(plan, problem):
    """Our motion and the segment problem (SegmentSpec) of each timestamp it solved."""
    specs = []
    solve_segment = motion_module.solve_segment

    def record(spec):
        specs.append(spec)
        return solve_segment(spec)

    motion_module.solve_segment = record
    try:
        return execute(plan, problem), specs
    finally:
        motion_module.solve_segment = solve_segment


def build_seconds(plans) -> float:
    """Seconds our solver spends once per process on these plans: building the programs they
    need (their sparsity patterns), and any other first-call work: a first pass over the plans
    minus a second, each plan solved cold (caches cleared) in both. In this process's CPU
    time: on a shared machine the difference of two wall times is mostly the other processes'
    noise (it read 0 s beside a ``make multiverse``)."""

    def one_pass() -> float:
        t0 = time.process_time()
        for plan, problem in plans:
            _cold()
            execute(plan, problem)
        return time.process_time() - t0

    first = one_pass()
    return max(0.0, first - one_pass())


def komo(plan, problem, motion, specs, init):
    """KOMO on the plan: (s, KOMO's own feasibility flag, eq, ineq, our verdict)."""
    import robotic as ry
    from komo_problem import judge, komo_problem, komo_trajectory, rai_config

    C = rai_config(problem)
    # rai draws random numbers while solving (unseeded, three runs of one plan took 14, 15 and
    # 20 evaluations): seeded, each repeat is the same computation.
    ry.rnd_seed(KOMO_SEED)
    t0 = time.perf_counter()
    K = komo_problem(C, problem, plan, motion, specs, init)
    solver = ry.NLP_Solver(K.nlp(), verbose=0)
    ret = solver.solve()
    seconds = time.perf_counter() - t0
    return (
        seconds,
        bool(ret.feasible),
        float(ret.eq),
        float(ret.ineq),
        judge(komo_trajectory(C, K, motion), specs),
    )


def _minimal(pool):
    return min(pool, key=lambda p: (p.makespan, len(p.steps)))


def main(n_problems: int = 6) -> None:
    try:
        import robotic  # noqa: F401
    except (ImportError, OSError) as exc:
        print(
            f"bench_geometry: skipped, rai's KOMO is not installed (pip install '.[bench]'): {exc}"
        )
        return
    from komo_problem import first_guesses, judge

    all_problems = load_problems().problems
    problems = all_problems[:n_problems]
    plan_set = PlanSet()  # the paper's: efficient plans
    plans = []
    for problem in problems:
        sols = plan_set.solve(problem)
        for hands, pool in (("one", sols.one_hand), ("two", sols.two_hand)):
            if pool:
                plans.append((problem, hands, _minimal(pool)))
    full = sum(len(s.one_hand) + len(s.two_hand) for s in map(plan_set.solve, all_problems))
    built = build_seconds([(plan, problem) for problem, _, plan in plans])
    share = built / full
    print(
        f"our program builds: {built:.2f} s for these plans' programs, amortised over the "
        f"{full} plans of a full prediction: {share * 1000:.1f} ms added per plan"
    )
    print(
        f"{'problem':>7} {'plan':>4} {'s':>2} {'ours ok':>7} {'ours ms':>8} "
        f"{'komo ok':>7} {'(own)':>5} {'komo ms':>8} {'ratio':>6} {'runs':>4} "
        f"{'1-start ok':>10} {'ms':>6} {'ratio':>6}"
    )
    rows: list[Row] = []
    for problem, hands, plan in plans:
        motion, specs = recorded(plan, problem)
        mine = judge(motion.trajectory, specs) if motion.feasible else None
        init = first_guesses(specs) if motion.feasible else None
        runs, single, komo_runs, komo_error = [], [], [], ""
        for _ in range(REPEATS):
            runs.append(ours(plan, problem)[0])
            if motion.feasible:
                single.append(ours_one_start(plan, problem, specs))
                try:
                    komo_runs.append(komo(plan, problem, motion, specs, init))
                except Exception as exc:  # KOMO's failure is data for this row
                    komo_error = f"KOMO raised {exc}"
                    break
                if sum(r[0] for r in komo_runs) > SLOW_PLAN:
                    break
        wall = min(runs) + share
        ok = motion.feasible and mine.feasible
        why = motion.reason if not motion.feasible else ("" if mine.feasible else mine.what)
        if komo_runs:
            kt = min(r[0] for r in komo_runs)
            # Feasible only if every repeat is (the repeats are the same deterministic problem).
            verdicts = [r[4] for r in komo_runs]
            kok = all(v.feasible for v in verdicts)
            own = all(r[1] for r in komo_runs)
            kwhy = "" if kok else max(verdicts, key=lambda v: v.worst).what
        else:
            kt, kok, own = float("nan"), False, False
            kwhy = komo_error or "not run: our solver found no keyframes/segments to give it"
        ratio = wall / kt if ok and kok else float("nan")
        one_ok = bool(single) and all(f for _, f in single)
        one = min((t for t, _ in single), default=float("nan")) + share
        one_ratio = one / kt if one_ok and kok else float("nan")
        rows.append(
            Row(
                problem.id,
                hands,
                plan.makespan,
                ok,
                why,
                wall,
                kok,
                own,
                kwhy,
                kt,
                one_ok,
                one,
                ratio,
                one_ratio,
            )
        )
        print(
            f"{problem.id:>7} {hands:>4} {plan.makespan:>2} {ok!s:>7} {wall * 1000:8.0f} "
            f"{kok!s:>7} {own!s:>5} {kt * 1000:8.0f} {ratio:6.2f} {len(runs):>4} "
            f"{one_ok!s:>10} {one * 1000:6.0f} {one_ratio:6.2f}",
            flush=True,
        )
    summary(rows)


def _ratios(label: str, rows: list[Row], ours: str, ratio: str) -> None:
    """One summary line: median and worst of the ``ratio`` column of ``rows``, and the median
    times of their ``ours`` column and of KOMO."""
    ratios = [getattr(r, ratio) for r in rows]
    print(
        f"{label} {statistics.median(ratios):.2f}, worst {max(ratios):.2f}; median ms ours "
        f"{statistics.median(getattr(r, ours) for r in rows) * 1000:.0f}, KOMO "
        f"{statistics.median(r.komo_s for r in rows) * 1000:.0f}"
    )


def summary(rows: list[Row]) -> None:
    n = len(rows)
    joint = [r for r in rows if r.ok and r.komo_ok]
    print(
        f"plans: {n}; feasible by our ruler (1 mm): ours {sum(r.ok for r in rows)}, KOMO "
        f"{sum(r.komo_ok for r in rows)} (KOMO's own flag: {sum(r.komo_own for r in rows)}), "
        f"both {len(joint)}"
    )
    if joint:
        _ratios(
            f"jointly feasible: median ratio ours/KOMO (targets <= {TARGET_MEDIAN}, "
            f"<= {TARGET_WORST} worst)",
            joint,
            ours="ours_s",
            ratio="ratio",
        )
    single = [r for r in rows if r.one_ok and r.komo_ok]
    print(
        f"one start each (the same work): ours feasible on {sum(r.one_ok for r in rows)}, "
        f"jointly with KOMO {len(single)}"
    )
    if single:
        _ratios("  median ratio ours/KOMO", single, ours="one_s", ratio="one_ratio")
    for r in rows:
        if not r.ok:
            print(f"  ours infeasible: problem {r.problem} {r.hands}-hand: {r.why}")
    for r in rows:
        if not r.komo_ok:
            print(f"  KOMO infeasible: problem {r.problem} {r.hands}-hand: {r.komo_why}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 6)
