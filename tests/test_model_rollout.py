"""Physics along plans on the paper's problems: the three facts the full model must show.

Real planner, geometry and DART. One run over problems 7, 8 and 34 (efficient plans) is shared
by the tests of this module.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cogmodel.cache import Cache
from cogmodel.geometry import execute
from cogmodel.model.outcome import PlanOutcome
from cogmodel.model.parts import NO_PHYSICS, Body, Execution
from cogmodel.model.predict import ModelRun, run_model
from cogmodel.model.rollout import Rollouts, assign_hands, rest_of_plan_fails
from cogmodel.scene import Pose, ProblemSet, load_problems
from cogmodel.symbolic import mirrored, solve
from cogmodel.symbolic.plan import Plan
from cogmodel.variants import FULL_EFFICIENT, SYMBOLIC_EFFICIENT, PlanSet

FACT_PROBLEMS = (7, 8, 34)


@pytest.fixture(scope="module")
def problem_set() -> ProblemSet:
    return load_problems()


@pytest.fixture(scope="module")
def run(problem_set: ProblemSet, tmp_path_factory: pytest.TempPathFactory) -> ModelRun:
    cache = tmp_path_factory.mktemp("cache")
    problems = [problem_set.problem(i) for i in FACT_PROBLEMS]
    return run_model(problems, [SYMBOLIC_EFFICIENT, FULL_EFFICIENT], cache_dir=cache, n_jobs=2)


def outcomes(run: ModelRun, problem: int, variant=FULL_EFFICIENT):
    return run.outcomes[problem][variant.plan_set, variant.execution]


def test_problem_7_no_one_hand_plan_survives(run: ModelRun) -> None:
    symbolic = outcomes(run, 7, SYMBOLIC_EFFICIENT)
    assert any(o.plan.one_hand for o in symbolic)  # the planner finds them ...
    full = outcomes(run, 7)
    one_hand = [o for o in full if o.plan.one_hand]
    assert one_hand and not any(o.survived for o in one_hand)  # ... physics rules them out
    assert all("fell" in (o.reason or "") for o in one_hand)
    assert any(o.survived for o in full if not o.plan.one_hand)
    p = run.predictions["full-efficient"].p_one([0.5, 1.0, 4.0])[:, 0]
    assert list(p) == [0.0, 0.0, 0.0]
    assert run.predictions["symbolic-efficient"].p_one(1.0)[0, 0] > 0


def _first_grasp(o) -> str:
    return o.plan.steps[0].move.obj


def test_problem_34_lifting_red_first_lets_yellow_fall(run: ModelRun) -> None:
    red_first = [o for o in outcomes(run, 34) if o.plan.one_hand and _first_grasp(o) == "R"]
    assert red_first
    for o in red_first:
        assert o.falls or "fell" in (o.reason or "")


def test_problem_8_recoverable_fall(run: ModelRun) -> None:
    full = outcomes(run, 8)
    recovered = [o for o in full if o.survived and o.falls]
    assert recovered, [(o.reason, o.falls) for o in full]
    # the fall costs 0.5 in f, and the symbolic variants ignore it
    vp = run.predictions["full-efficient"]
    (sol,) = [s for s in vp.solutions if s.problem == 8]
    for o in recovered:
        assert o.plan.makespan + 0.5 * (o.plan.multi_block_moves + len(o.falls)) in sol.cost
    assert not any(o.falls for o in outcomes(run, 8, SYMBOLIC_EFFICIENT))


def test_rest_of_plan_fails(run: ModelRun, problem_set: ProblemSet) -> None:
    problem = problem_set.problem(8)
    o = next(o for o in outcomes(run, 8) if o.survived and o.falls)
    t = o.falls[0]
    # From the initial scene (nothing fell) the rest of this plan cannot start: the first moves
    # were skipped. From the target scene it fails too: its blocks would be fixed already.
    assert rest_of_plan_fails(problem, problem.target, o.plan, o.plan.makespan) is None
    knocked = problem.target.with_poses({"Y": Pose(-0.2, 0.025, 1.5708)})
    reason = rest_of_plan_fails(problem, knocked, o.plan, o.plan.makespan)
    assert reason is not None and "Y" in reason
    assert t < o.plan.makespan


def test_geometry_reasons_are_recorded(run: ModelRun) -> None:
    for i in FACT_PROBLEMS:
        for o in outcomes(run, i):
            assert o.survived == (o.reason is None)
            assert (o.effort is not None) == o.survived


def test_symbolic_variants_compute_no_geometry(
    problem_set: ProblemSet, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import cogmodel.model.parts as parts
    import cogmodel.model.rollout as rollout

    def forbidden(*args, **kwargs):
        raise AssertionError("geometry was computed for a symbolic variant")

    monkeypatch.setattr(rollout, "advance", forbidden)
    monkeypatch.setattr(parts, "check_thresholds", forbidden)
    run = run_model([problem_set.problem(8)], [SYMBOLIC_EFFICIENT], cache_dir=tmp_path)
    assert run.predictions["symbolic-efficient"].solutions[0].cost


def test_both_hand_assignments_are_executed_and_the_cheaper_one_is_used():
    """The rollout executes a plan's own hand assignment and its mirror image, uses the one
    that survives (the cheaper by more than the body's tie band if both do, else the own) and
    reports both efforts. (Problem 28's shortest two-hand plan: infeasible for its own
    assignment when this was written; the assertions hold whichever assignments the geometry
    can execute.)"""
    problem = load_problems().problem(28)
    plan = min(
        (p for p in solve(problem, "efficient").plans if not p.one_hand),
        key=lambda p: (p.makespan, len(p.steps)),
    )
    own, other = execute(plan, problem), execute(mirrored(plan), problem)
    plan_set = PlanSet("efficient")
    body = Body()
    out = Rollouts(problem, Cache(enabled=False)).outcome(plan, plan_set, Execution(body=body))
    assert out.plan == plan
    own_effort, mirror_effort = out.assignment_efforts
    assert (own_effort is not None, mirror_effort is not None) == (own.feasible, other.feasible)
    if own.feasible:
        assert own_effort == pytest.approx(own.effort, rel=1e-9)
    if other.feasible:
        assert mirror_effort == pytest.approx(other.effort, rel=1e-9)
    cheaper = not own.feasible or other.effort < own.effort * (1 - body.hand_tie)
    assert out.mirrored == (other.feasible and cheaper)
    assert out.survived == (own.feasible or other.feasible)
    if out.survived:
        executed = other if out.mirrored else own
        assert out.effort == pytest.approx(executed.effort, rel=1e-9)
    strict = Execution(NO_PHYSICS, Body(choose_hands=False))
    kept = Rollouts(problem, Cache(enabled=False)).outcome(plan, plan_set, strict)
    assert not kept.mirrored and kept.survived == own.feasible
    assert kept.failure == (None if own.feasible else "geometry")
    assert kept.assignment_efforts is None


def test_the_hand_assignment_rule_breaks_ties_to_the_own_assignment():
    """Within the tie band the own assignment wins (so noise in near-equal efforts decides
    nothing); a survivor beats a failure; of two failures, the one that got past geometry."""
    plan = Plan(0, ())

    def run(effort=None, failure=None) -> PlanOutcome:
        survived = failure is None
        return PlanOutcome(plan, "dart", survived, (), effort, failure, failure)

    tie = 0.01
    assert not assign_hands(run(1.0), run(0.995), tie).mirrored
    assert assign_hands(run(1.0), run(0.98), tie).mirrored
    assert not assign_hands(run(1.0), run(1.5), tie).mirrored
    chosen = assign_hands(run(failure="fall"), run(2.0), tie)
    assert chosen.mirrored and chosen.survived and chosen.assignment_efforts == (None, 2.0)
    assert not assign_hands(run(1.0), run(failure="geometry"), tie).mirrored
    both = assign_hands(run(failure="geometry"), run(failure="fall"), tie)
    assert both.mirrored and both.failure == "fall"
    neither = assign_hands(run(failure="fall"), run(failure="geometry"), tie)
    assert not neither.mirrored and neither.reason == "fall; mirrored: geometry"
