"""A steadying hand (issue 15 item 4, beyond the paper): Steady/Release in the rules and the
schedule, the pinch that holds the block still in the geometry, the steadied block fixed in the
physics check, and the plan-set part that is off in the paper's variants."""

from __future__ import annotations

import csv
import hashlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cogmodel.cache import Cache
from cogmodel.cli import main
from cogmodel.geometry.keyframes import probes
from cogmodel.geometry.motion import execute
from cogmodel.geometry.trajectory import TrajectorySettings
from cogmodel.model.parts import Body, Execution, Physics
from cogmodel.model.rollout import Rollouts
from cogmodel.model.variants import PAPER_VARIANTS, PRESETS
from cogmodel.physics import DART, Perception, perceived_stability
from cogmodel.report.tables import solution_rows
from cogmodel.scene import DEFAULT_PROBLEMS, Pose, load_problems
from cogmodel.symbolic import HANDS, Move, apply, is_goal, legal_moves, solve, why_not, world
from cogmodel.variants import PlanSet, run_model

L, R = HANDS
pytestmark = pytest.mark.skipif(not DEFAULT_PROBLEMS.exists(), reason="no problems/paper.toml")

#: The steadying solution of problem 14: hold Y still while the other hand moves B to Y's middle.
STEADY_14 = (
    (1, Move("steady", "Y", L)),
    (2, Move("grasp", "B", R)),
    (3, Move("fix", "B", R, "Y")),
    (4, Move("release", "Y", L)),
)


#: The noisy variants with and without the lift check and the steadying hand.
NOISY = ("full-efficient-noisy", "full-efficient-noisy-lifts", "full-efficient-noisy-steady")
REPORTED = Path(__file__).parent.parent / "reports" / "solutions.csv"


def problem(i: int):
    return load_problems().problem(i)


def plans_14() -> tuple:
    """Problem 14's one-hand solution and its steadying one."""
    on = PlanSet("efficient", steady=True).solve(problem(14))
    return on.one_hand[0], on.two_hand[0]


def steps(plan) -> tuple:
    return tuple((s.t, s.move) for s in plan.steps)


def test_problem_14_gets_a_two_hand_steadying_solution() -> None:
    off = PlanSet("all").solve(problem(14))
    assert [p.one_hand for p in off.plans] == [True]  # the paper's sets: one plan, one hand
    on = PlanSet("all", steady=True).solve(problem(14))
    assert off.plans[0] in on.plans
    two = on.two_hand
    assert two and all(any(s.move.kind == "steady" for s in p.steps) for p in two)
    assert steps(two[0]) == STEADY_14
    efficient = PlanSet("efficient", steady=True).solve(problem(14))
    assert [steps(p) for p in efficient.two_hand] == [STEADY_14]


#: sha256 of repr() of every plan of every paper problem, in order, for the efficient then the
#: "all" set (Fix rule final, max_extra_moves 2), computed with the code before steadying
#: (commit 84e1505): 508 + 623 plans.
ENUMERATION_BEFORE = "b703f6df64b44c186f449a75e169ede8259f2ce29076f261b9bd9616c49034ea"


def test_with_steadying_off_every_plan_set_is_unchanged() -> None:
    h, n = hashlib.sha256(), 0
    for which in ("efficient", "all"):
        for p in load_problems().problems:
            for plan in PlanSet(which).solve(p).plans:
                assert not any(s.move.kind in ("steady", "release") for s in plan.steps)
                h.update(repr(plan).encode())
                n += 1
    assert (n, h.hexdigest()) == (508 + 623, ENUMERATION_BEFORE)


def test_plans_command_shows_the_steadying_solutions(capsys: pytest.CaptureFixture) -> None:
    assert main(["plans", "14", "--set", "efficient", "--steady"]) == 0
    out = capsys.readouterr().out
    assert "1 one-hand and 1 two-hand solutions" in out
    assert (
        "1 Steady(Y, handL) | 2 Grasp(B, handR) | 3 Fix(B, Y, handR) | 4 Release(Y, handL)" in out
    )


def test_steady_and_release_preconditions() -> None:
    w = world(problem(14), steady=True)
    offered = {str(m) for m in legal_moves(w, w.start)}
    # Y carries B, which is still to move; R and B touch no block still to move.
    assert "Steady(Y, handL)" in offered and "Steady(Y, handR)" in offered
    assert not {"Steady(R, handL)", "Steady(B, handL)"} & offered
    assert not any(m.kind == "steady" for m in legal_moves(world(problem(14)), w.start))
    s1 = apply(w, w.start, Move("steady", "Y", L))[0]
    assert not is_goal(s1)
    # (letting go at once is legal; the search drops it as a repeated state)
    assert {str(m) for m in legal_moves(w, s1)} == {"Grasp(B, handR)", "Release(Y, handL)"}
    assert why_not(w, s1, Move("grasp", "B", L)) == "handL steadies Y"
    assert why_not(w, s1, Move("steady", "Y", R)) == "cannot steady Y: a hand is not empty"
    s2 = apply(w, s1, Move("grasp", "B", R))[0]
    assert "other hand is not empty" in why_not(w, s2, Move("release", "Y", L))
    s3 = apply(w, s2, Move("fix", "B", R, "Y"))[0]
    assert not is_goal(s3)  # every block fixed, but a hand still steadies Y
    assert is_goal(apply(w, s3, Move("release", "Y", L))[0])


def test_the_working_hand_may_not_take_away_what_the_steadied_block_rests_on() -> None:
    w = world(problem(15), steady=True)  # a tower R, Y, B: nothing in place yet
    state = apply(w, w.start, Move("steady", "Y", L))[0]
    assert why_not(w, state, Move("grasp", "R", R)) == "cannot grasp R: the steadied Y rests on it"
    assert why_not(w, state, Move("grasp", "Y", R)) == "cannot grasp Y: Y is steadied"
    assert why_not(w, state, Move("grasp", "B", R)) is None


def test_the_steadying_hand_holds_the_block_still_while_the_other_works() -> None:
    p14 = problem(14)
    plan = solve(p14, "all", max_extra_moves=2, steady=True).two_hand[0]
    motion = execute(plan, p14)
    assert motion.feasible, motion.reason
    assert [("Y" in held) for held in motion.held] == [True, True, True, False]
    steps_per_t = TrajectorySettings().steps
    pinch = motion.hands[L][steps_per_t]  # where Steady(Y) ends
    during = motion.hands[L][steps_per_t : 3 * steps_per_t + 1]
    assert np.abs(during - pinch).max() < 1e-6  # it does not give way while B is moved
    y = p14.initial.block("Y").pose
    assert abs(pinch[0] - y.x) <= 0.04 + 1e-9 and abs(pinch[1] - y.z) < 1e-6  # on Y's long axis
    assert np.ptp(motion.blocks["Y"], axis=0).max() == 0.0
    gaps = [
        np.linalg.norm(probes(Pose(*a))[0][0] - probes(Pose(*b))[0][0])
        for a, b in zip(motion.hands[L], motion.hands[R], strict=True)
    ]
    settings = TrajectorySettings()
    assert min(gaps) >= settings.separation - settings.tolerance


def test_a_steadied_block_is_fixed_in_the_physics_check() -> None:
    """Problem 14's target (B in Y's middle, Y lying offset on R) stands in DART but is judged
    fragile under perceptual noise; with Y steadied (fixed in the check) it surely stands."""
    p14 = problem(14)
    plan = solve(p14, "all", max_extra_moves=2, steady=True).two_hand[0]
    motion = execute(plan, p14)
    scene, held = motion.configurations[2], motion.held[2]  # B fixed on Y, Y steadied
    assert held == frozenset({"Y"})
    steadied = perceived_stability(scene, Perception(), engine=DART, held=held)
    free = perceived_stability(scene, Perception(), engine=DART)
    assert steadied.p_stable == 1.0
    assert free.p_stable < 0.5


def test_steadying_is_off_in_the_paper_variants_and_on_in_its_own() -> None:
    for name in PAPER_VARIANTS:
        assert not PRESETS[name].plan_set.steady
        assert "steady" not in PRESETS[name].describe()
    for name, base in (
        ("full-steady", "full"),
        ("full-efficient-noisy-steady", "full-efficient-noisy"),
    ):
        v = PRESETS[name]
        assert v.plan_set.steady and "steady=True" in v.describe()
        plain = PlanSet(v.plan_set.which)
        unlifted = replace(v.physics, check_lifts=False)
        assert v.swap(base, plan_set=plain, physics=unlifted) == PRESETS[base]
    lifts = PRESETS["full-efficient-noisy-lifts"]
    assert not lifts.plan_set.steady and "check_lifts=True" in lifts.describe()
    assert (
        lifts.swap("x", plan_set=PRESETS["full-efficient-noisy-steady"].plan_set)
        == (PRESETS["full-efficient-noisy-steady"])
    )


def test_a_lift_check_needs_an_engine() -> None:
    with pytest.raises(ValueError, match="check_lifts=True"):
        Physics(None, check_lifts=True)


def test_the_lift_check_is_off_in_the_paper_variants_and_their_outcomes_are_unchanged(
    tmp_path: Path,
) -> None:
    """Problems 4 and 14 under the paper's full models (and the noisy one): the solutions rows
    as committed in reports/solutions.csv. The verdicts and counts must be equal; efforts (and
    the costs that add them) only within 5 %, what holds across BLAS kernels (README)."""
    names = (*PAPER_VARIANTS, "full-efficient-noisy")
    for name in names:
        assert not PRESETS[name].physics.check_lifts
        assert "check_lifts" not in PRESETS[name].describe()
    run = run_model([problem(4), problem(14)], [PRESETS[n] for n in names], cache_dir=tmp_path)
    got = [{k: str(v) for k, v in row.items()} for row in solution_rows(run)]
    with REPORTED.open(newline="") as f:
        committed = [
            r for r in csv.DictReader(f) if r["problem"] in ("4", "14") and r["variant"] in names
        ]
    key = lambda r: (r["variant"], r["problem"], r["solution"])  # noqa: E731
    got, committed = sorted(got, key=key), sorted(committed, key=key)
    assert [key(r) for r in got] == [key(r) for r in committed]
    approximate = {"effort", "effort_own", "effort_mirror", "cost"}
    for mine, theirs in zip(got, committed, strict=True):
        assert mine.keys() == theirs.keys()
        for column in mine.keys() - approximate:
            assert mine[column] == theirs[column], (key(mine), column)
        for column in approximate & mine.keys():
            if theirs[column] not in ("", "inf", "nan"):
                assert float(mine[column]) == pytest.approx(float(theirs[column]), rel=0.05)
            else:
                assert mine[column] == theirs[column], (key(mine), column)


def test_lifting_b_off_y_is_checked_and_steadying_y_makes_problem_14_safer(
    tmp_path: Path,
) -> None:
    """The fragile moment of problem 14, B lifted off Y (Y 1.6 mm inside R's edge), is seen only
    with the lift check; with Y steadied it surely stands, so the steadying plan now has a
    higher P(stable) and fewer expected falls than the one-hand plan (both end in the target,
    14 of 32 samples standing)."""
    p14 = problem(14)
    rollouts = Rollouts(p14, Cache(tmp_path))
    one_hand, steadying = (
        {n: rollouts.outcome(plan, PRESETS[n].plan_set, PRESETS[n].execution) for n in NOISY}
        for plan in plans_14()
    )
    for o in (*one_hand.values(), *steadying.values()):
        assert o.survived and not o.falls and not o.lift_falls
    # Without the lift check: the same P(stable), the target's.
    assert one_hand["full-efficient-noisy"].p_stable == pytest.approx(14 / 32)
    # With it: one more configuration per Fix, B 3 cm above Y.
    lifted_b = one_hand["full-efficient-noisy-steady"].perceived[1]
    assert len(one_hand["full-efficient-noisy-steady"].perceived) == 3
    assert 0.3 < lifted_b.p_stable < 0.7  # 14/32 under the prior
    assert one_hand["full-efficient-noisy-lifts"] == one_hand["full-efficient-noisy-steady"]
    steady = steadying["full-efficient-noisy-steady"]
    assert len(steady.perceived) == 5 and steady.perceived[2].p_stable == 1.0  # Y steadied
    assert steady.p_stable > one_hand["full-efficient-noisy-steady"].p_stable
    assert steady.expected_falls < one_hand["full-efficient-noisy-steady"].expected_falls
    assert steady.p_stable == pytest.approx(7 / 8 * 14 / 32)  # its first configuration: 7 of 8


def test_without_noise_the_lift_check_is_the_deterministic_check(tmp_path: Path) -> None:
    """Zero perceptual noise: every configuration's P(stable), lifted ones included, is 1 or 0
    with the unperturbed verdict, and the outcomes are the deterministic physics'. Problem 14
    as given (every lift stands), and with Y 5 mm past R's edge, where B's weight alone keeps Y
    on R: lifting B off it drops Y, which the rest of the plan cannot recover from."""
    p14 = problem(14)
    y = p14.initial.block("Y").pose
    past = Pose(-0.0300, y.z, y.angle)
    tipping = replace(p14, initial=p14.initial.with_poses({"Y": past}))
    exact = Physics(DART, check_lifts=True)
    zero = Physics(DART, perception=Perception(0.0, 0.0, 0.0), check_lifts=True)
    plans = PlanSet("all", steady=True)
    seen_fall = False
    for prob in (p14, tipping):
        rollouts = Rollouts(prob, Cache(tmp_path))
        for plan in plans.solve(p14).plans:
            a = rollouts.outcome(plan, plans, Execution(exact, Body()))
            b = rollouts.outcome(plan, plans, Execution(zero, Body()))
            assert (a.survived, a.falls, a.lift_falls, a.effort, a.reason, a.failure) == (
                b.survived,
                b.falls,
                b.lift_falls,
                b.effort,
                b.reason,
                b.failure,
            )
            assert all(c.n == 1 for c in b.perceived)
            lifts = len({s.t for s in plan.steps if s.move.kind in ("place", "fix")})
            if a.survived:
                assert len(b.perceived) == plan.makespan + lifts
                assert b.expected_falls == a.recoverable_falls
            elif "as the load was lifted" in (a.reason or ""):
                seen_fall = True
                assert b.perceived[-1].standing == 0
    one_hand = Rollouts(tipping, Cache(tmp_path)).outcome(
        plans_14()[0], plans, Execution(exact, Body())
    )
    assert not one_hand.survived and one_hand.reason.startswith("t=2: fell as the load was lifted")
    assert seen_fall


@pytest.mark.slow
def test_steadying_gives_problem_14_a_two_hand_probability() -> None:
    variants = [PRESETS[n] for n in ("full", "full-steady")]
    run = run_model([problem(14)], variants)
    assert run.predictions["full"].p_one([1.0])[0, 0] == 1.0
    assert 0.5 < run.predictions["full-steady"].p_one([1.0])[0, 0] < 1.0
