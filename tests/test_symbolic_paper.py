"""The symbolic planner on the paper's 34 problems (problems/paper.toml)."""

from __future__ import annotations

import hashlib
import json

import pytest

from cogmodel.cli import main
from cogmodel.model.parts import PlanSet
from cogmodel.scene import DEFAULT_PROBLEMS, load_problems
from cogmodel.symbolic import (
    FIXED,
    Budget,
    is_goal,
    mirrored,
    replay,
    schedule,
    shortest_length,
    solve,
    world,
)

pytestmark = pytest.mark.skipif(not DEFAULT_PROBLEMS.exists(), reason="no problems/paper.toml")

QUICK = Budget(nodes=20_000)


@pytest.fixture(scope="module")
def problems():
    return load_problems().problems


def test_every_problem_has_a_one_hand_solution(problems) -> None:
    for p in problems:
        found = shortest_length(world(p, ("handL",)), "efficient")
        assert found is not None, f"problem {p.id}"
        assert found[0] % 2 == 0


def test_problem_1_blue_never_moves(problems) -> None:
    p = next(p for p in problems if p.id == 1)
    w = world(p)
    assert w.start[w.index["B"]] == FIXED
    sols = solve(p, "efficient")
    assert sols.stats.complete
    assert all(s.move.obj != "B" for plan in sols.plans for s in plan.steps)
    assert (sols.min_s(one_hand=True), sols.min_s(one_hand=False)) == (6, 2)


def test_efficient_is_a_subset_of_all_where_both_complete(problems) -> None:
    for p in problems[:14]:
        eff, every = solve(p, "efficient", budget=QUICK), solve(p, "all", budget=QUICK)
        if eff.stats.complete and every.stats.complete:
            assert {x.steps for x in eff.plans} <= {x.steps for x in every.plans}, p.id
        assert eff.min_s(one_hand=True) is not None


def test_plans_command_json(capsys) -> None:
    assert main(["plans", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["problem"] == 1 and out["set"] == "efficient" and out["complete"]
    best = out["solutions"][0]
    assert best["s"] == 2 and not best["one_hand"]
    assert [s["t"] for s in best["steps"]] == [1, 1, 2, 2]


def test_plans_command_reports_an_exhausted_budget(capsys) -> None:
    assert main(["plans", "15", "--nodes", "100"]) == 0
    err = capsys.readouterr().err
    assert "search stopped early" in err and "node budget of 100 " in err


def test_plans_command_unknown_problem(capsys) -> None:
    assert main(["plans", "99"]) == 2
    assert "no problem 99" in capsys.readouterr().err


@pytest.mark.slow
def test_summary_json_covers_every_problem_and_both_sets(capsys) -> None:
    assert main(["plans", "--summary", "--json", "--nodes", "50000"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 68
    assert set(rows[0]) == {
        "problem",
        "set",
        "n_one_hand",
        "n_two_hand",
        "min_s_one_hand",
        "min_s_two_hand",
    }
    assert all(r["n_one_hand"] > 0 for r in rows)


@pytest.mark.slow
@pytest.mark.parametrize("plan_set", ["efficient", "all"])
def test_mcts_finds_every_minimal_makespan_solution(problems, plan_set) -> None:
    for p in problems:
        exact = solve(p, plan_set, budget=Budget(nodes=100_000))
        s_min = exact.plans[0].makespan
        optimal = {x.steps for x in exact.plans if x.makespan == s_min}
        found = solve(p, plan_set, method="mcts", seed=0)
        assert optimal <= {x.steps for x in found.plans}, p.id


def plan_set_digest(problems, fix_rule: str) -> str:
    """One hash of every paper problem's plan set under both plan sets (the model's PlanSet
    defaults): a change to any plan of any set changes it."""
    digest = hashlib.sha256()
    for which in ("all", "efficient"):
        for p in problems:
            digest.update(f"{fix_rule}/{which}/{p.id}".encode())
            for plan in PlanSet(which, fix_rule=fix_rule).solve(p).plans:  # type: ignore[arg-type]
                digest.update(str(plan.skeleton()).encode())
    return digest.hexdigest()


#: The digests of the plan sets of main at 84e1505 (before the search's admissible bound on the
#: moves left and the schedule fix of the relative rule), which must leave every set unchanged.
PLAN_SET_DIGESTS = {
    "final": "3afbfea7d8d6642ef508b5711c6e7820d4a728d17a2f4da45456793755ba69c8",
    "relative": "3bb4eb81de114fedd75d8b61c497bb657f1f1d4cf93801dfeb28b2d029f940df",
}


@pytest.mark.parametrize("fix_rule", ["final", pytest.param("relative", marks=pytest.mark.slow)])
def test_the_enumeration_gives_the_same_plan_sets(problems, fix_rule: str) -> None:
    assert plan_set_digest(problems, fix_rule) == PLAN_SET_DIGESTS[fix_rule]


@pytest.mark.parametrize("fix_rule", ["final", "relative"])
@pytest.mark.parametrize("pid", [8, 26])
def test_every_plan_and_its_mirror_image_replays_to_the_goal(problems, pid, fix_rule) -> None:
    """A plan's timestamps replayed from the start (as the rollout does after a fall) apply
    with either hand assignment. Problems 8 (two blocks leaning on each other, grasped at once)
    and 26 (a bridge and its pier grasped at once) have bound-4 plans that a replay taking
    each timestamp's first applying order refused, which stopped `cogmodel multiverse`."""
    p = next(p for p in problems if p.id == pid)
    w = world(p, fix_rule=fix_rule)
    for plan in solve(p, "all", fix_rule=fix_rule, max_extra_moves=4).plans:
        for q in (plan, mirrored(plan)):
            done = replay(w, w.start, [q.at(t) for t in range(1, q.makespan + 1)])
            assert done.failure is None and is_goal(done.state), (q, done.failure)
            assert schedule(w, done.moves) == q
