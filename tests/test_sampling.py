"""The sampled plan set: random walks down the enumeration's tree, weighted to the population."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from cogmodel.model.choice import MeanRule, SolutionCosts, SumRule, sampled_se
from cogmodel.model.parts import PlanSet
from cogmodel.model.predict import run_model
from cogmodel.model.variants import SYMBOLIC_EFFICIENT
from cogmodel.report.tables import write_run_tables
from cogmodel.scene import load_problems
from cogmodel.symbolic import solve, world
from cogmodel.symbolic.examples import swap_problem
from cogmodel.symbolic.sampling import SE_BOUND, Walker
from cogmodel.symbolic.search import _Graph
from cogmodel.symbolic.state import is_goal, symmetric_key


def proxy(plan) -> float:
    return math.exp(-(plan.makespan + 0.5 * plan.multi_block_moves))


def test_sampled_plans_come_from_the_enumerated_set_and_estimate_its_sums() -> None:
    """Every sampled plan is one the enumeration finds, and the weighted sums of each class are
    within four standard errors of the enumerated ones (the estimator is unbiased)."""
    problem = swap_problem()
    exact = solve(problem, "efficient", max_extra_moves=2)
    sampled = solve(problem, "efficient", method="sampled", seed=3, max_extra_moves=2)
    assert set(sampled.plans) <= set(exact.plans)
    assert sampled.stats.complete and "below" in sampled.stats.message
    for c in sampled.sample:
        truth = sum(proxy(p) for p in exact.plans if p.one_hand == c.one_hand)
        est = sum(v * proxy(sampled.plans[k]) for k, v, _ in c.hits)
        second = sum(v2 * proxy(sampled.plans[k]) ** 2 for k, _, v2 in c.hits)
        se = math.sqrt(max(second - est**2, 0.0) / (c.walks - 1))
        assert abs(est - truth) < 4 * se + 1e-12, (c.one_hand, est, truth, se)
        assert all(sampled.plans[k].one_hand == c.one_hand for k, _, _ in c.hits)


def test_multiplicities_count_every_leaf_of_the_tree_once() -> None:
    """Summed over the enumerated two-hand plans, the multiplicities are the number of goal
    leaves of the depth-first tree with a two-hand sequence (counted here by brute force)."""
    problem = swap_problem()
    w = world(problem)
    exact = solve(problem, "efficient", max_extra_moves=2)
    bound = min(len(p.steps) for p in exact.two_hand) + 2
    walker = Walker(w, _Graph(w, "efficient"), bound, two_hand=True)
    leaves = 0

    def dfs(state, opened, path, depth) -> None:
        nonlocal leaves
        if is_goal(state):
            leaves += opened > len(w.hands)
            return
        for _, nxt, key, opens in walker.children(state, opened, path, depth):
            path.add(key)
            dfs(nxt, max(opened, opens), path, depth + 1)
            path.discard(key)

    dfs(w.start, 1, {symmetric_key(w.start)}, 0)
    assert leaves > len(exact.two_hand)  # interleavings: several leaves per plan
    assert sum(walker.multiplicity(p) for p in exact.two_hand) == leaves


def test_the_sample_is_seeded() -> None:
    problem = swap_problem()
    a = solve(problem, "efficient", method="sampled", seed=1, max_extra_moves=2)
    b = solve.__wrapped__(problem, "efficient", method="sampled", seed=1, max_extra_moves=2)
    assert a == b and a.sample == b.sample


def test_weighted_sum_rule_counts_a_solution_as_often_as_its_weight() -> None:
    plain = SolutionCosts(1, (True, False, False), (3.0, 1.0, 1.0))
    weighted = SolutionCosts(1, (True, False), (3.0, 1.0), (1.0, 2.0), (1.0, 4.0), (10, 10))
    betas = np.array([0.0, 0.5, 1.0, 2.0])
    assert np.allclose(SumRule().p_one(weighted, betas), SumRule().p_one(plain, betas))
    assert np.allclose(MeanRule().p_one(weighted, betas), MeanRule().p_one(plain, betas))


def test_sampled_se_is_the_delta_method_over_the_walks() -> None:
    """Per-walk values drawn by hand: the standard error matches the delta method over them."""
    rng = np.random.default_rng(0)
    n = 50
    # one-hand walks: solution 0 (cost 3) or nothing; two-hand: solution 1 (cost 1) or 2 (cost 2)
    v_one = np.where(rng.random(n) < 0.5, rng.uniform(1, 3, n), 0.0)
    pick = rng.random(n) < 0.5
    v_two = rng.uniform(1, 3, n)
    costs = np.array([3.0, 1.0, 2.0])
    sol = SolutionCosts(
        1,
        (True, False, False),
        tuple(costs),
        (v_one.sum() / n, v_two[pick].sum() / n, v_two[~pick].sum() / n),
        ((v_one**2).sum() / n, (v_two[pick] ** 2).sum() / n, (v_two[~pick] ** 2).sum() / n),
        (n, n),
    )
    y_one = v_one * math.exp(-3.0)
    y_two = np.where(pick, v_two * math.exp(-1.0), v_two * math.exp(-2.0))
    s1, s2 = y_one.mean(), y_two.mean()
    var1, var2 = y_one.var() / (n - 1), y_two.var() / (n - 1)
    want = math.sqrt(s2**2 * var1 + s1**2 * var2) / (s1 + s2) ** 2
    assert sampled_se(sol, SumRule(), np.array([1.0]))[0] == pytest.approx(want)
    assert SumRule().p_one(sol, 1.0)[0] == pytest.approx(s1 / (s1 + s2))
    assert np.isnan(sampled_se(sol, MeanRule(), np.array([1.0]))[0])


def test_the_scale_problem_file_holds_the_row_reversals() -> None:
    problems = load_problems("problems/scale.toml").problems
    assert [len(p.initial.blocks) for p in problems] == [4, 6]
    for p in problems:
        xs = {b.name: b.pose.x for b in p.initial.blocks}
        target = {b.name: b.pose.x for b in p.target.blocks}
        names = sorted(xs, key=xs.get)
        assert sorted(target, key=target.get) == names[::-1]
        assert np.allclose(np.diff(sorted(xs.values())), 0.08)
    assert 0 < SE_BOUND <= 0.02


def test_a_sampled_variant_predicts_with_its_standard_error(tmp_path) -> None:
    """run_model weights a sampled set's surviving solutions; predictions.csv gives the SE for it
    and leaves it empty for the enumerated set."""
    exact = SYMBOLIC_EFFICIENT
    sampled = exact.swap("sampled", plan_set=PlanSet("efficient", method="sampled", seed=2))
    run = run_model([swap_problem()], [exact, sampled], cache_dir=tmp_path / "c")
    p_exact = run.predictions["symbolic-efficient"].p_one(1.0)[0, 0]
    p, se = run.predictions["sampled"].p_one(1.0)[0, 0], run.predictions["sampled"].p_one_se(1.0)
    assert 0 < se[0, 0] < SE_BOUND and abs(p - p_exact) < 4 * se[0, 0]
    assert np.isnan(run.predictions["symbolic-efficient"].p_one_se(1.0)).all()
    pred, _ = write_run_tables(run, tmp_path, {"symbolic-efficient": [1], "sampled": [1]})
    with pred.open() as f:
        rows = {r["variant"]: r for r in csv.DictReader(f)}
    assert rows["symbolic-efficient"]["p_one_hand_se"] == ""
    assert float(rows["sampled"]["p_one_hand_se"]) == pytest.approx(se[0, 0], abs=1e-6)
