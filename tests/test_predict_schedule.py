"""Scheduling: problems cut into prefix tasks, handed out largest first with workers kept on
different problems, give the serial outcomes."""

from __future__ import annotations

from pathlib import Path

import pytest

from cogmodel.cache import Cache
from cogmodel.model.predict import Task, plan_nodes, plan_tasks, run_model, schedule, tree_size
from cogmodel.model.rollout import Rollouts
from cogmodel.scene import load_problems
from cogmodel.variants import FULL_EFFICIENT, PRESETS, SYMBOLIC

# Cheap problems with geometry (problem 7 has 60 outcomes over the presets); 26 is the big one.
CHEAP = (2, 7)


def solutions_of(problems: list, variants: list) -> dict:
    plan_sets = dict.fromkeys(v.plan_set for v in variants)
    return {(p.id, ps): ps.solve(p) for p in problems for ps in plan_sets}


def test_tasks_partition_every_plan_set_in_the_planners_order() -> None:
    ps = load_problems()
    problems = [ps.problem(i) for i in (2, 7, 26)]
    solutions = solutions_of(problems, list(PRESETS.values()))
    tasks = plan_tasks(problems, solutions, max_share=0.05)
    works = [t.work for t in tasks]
    assert works == sorted(works, reverse=True)  # largest first
    total = sum(
        tree_size(plan_nodes({k[1]: s for k, s in solutions.items() if k[0] == p.id}))
        for p in problems
    )
    # problem 26 alone is most of this work: it must be cut, and no task may exceed 5%
    assert sum(t.problem.id == 26 for t in tasks) > 10
    assert max(works) <= 0.05 * total
    for (pid, plan_set), sols in solutions.items():
        parts = [t.plans[plan_set] for t in tasks if t.problem.id == pid]
        got = [q for part in parts for q in part]
        assert sorted(map(sols.plans.index, got)) == list(range(len(sols.plans)))
        for part in parts:  # each task keeps the planner's order
            idx = [sols.plans.index(q) for q in part]
            assert idx == sorted(idx)


def test_schedule_keeps_workers_on_different_problems_while_it_can() -> None:
    ps = load_problems()
    a, b, c = (ps.problem(i) for i in (26, 2, 7))
    tasks = [Task(a, {}, 10) for _ in range(4)] + [Task(b, {}, 5), Task(c, {}, 5)]
    assert schedule(tasks, 1) == tasks  # one worker: largest first
    order = schedule(tasks, 2)
    # worker 1 takes a's first part; worker 2 b, then c (a is taken); at t = 10 both are free:
    # a's second part, and then a's third, as only a is left
    assert [t.problem.id for t in order] == [26, 2, 7, 26, 26, 26]
    assert sorted(map(id, order)) == sorted(map(id, tasks))
    # as many workers as problems: each problem starts on its own worker
    assert [t.problem.id for t in schedule(tasks, 3)][:3] == [26, 2, 7]


def serial_outcomes(problems: list, variants: list, cache: Cache) -> dict:
    """The reference: each problem's plans rolled out one after another, in the planner's order."""
    out = {}
    for p in problems:
        rollouts = Rollouts(p, cache)
        for v in variants:
            plans = v.plan_set.solve(p).plans
            key = (v.plan_set, v.execution)
            out[p.id, key] = tuple(rollouts.outcome(q, *key) for q in plans)
    return out


@pytest.mark.parametrize("n_jobs", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_split_tasks_give_the_serial_outcomes(tmp_path: Path, n_jobs: int) -> None:
    ps = load_problems()
    problems = [ps.problem(i) for i in CHEAP]
    variants = [FULL_EFFICIENT, SYMBOLIC, PRESETS["full-pymunk"]]
    assert len(plan_tasks(problems, solutions_of(problems, variants))) > 2 * len(problems)
    cache = Cache(tmp_path)
    # The reference fills the per-step cache, so the run below re-assembles each problem's
    # outcomes from its tasks without solving trajectories again (the merge is under test).
    want = serial_outcomes(problems, variants, cache)
    run = run_model(problems, variants, cache_dir=tmp_path, n_jobs=n_jobs)
    for (pid, key), outcomes in want.items():
        assert run.outcomes[pid][key] == outcomes
    # the merged outcomes were cached whole, under the keys a warm run reads
    again = run_model(problems, variants, cache_dir=tmp_path, n_jobs=n_jobs)
    assert again.outcomes == run.outcomes
