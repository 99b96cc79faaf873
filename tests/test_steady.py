"""A steadying hand (issue 15 item 4, beyond the paper): Steady/Release in the rules and the
schedule, the pinch that holds the block still in the geometry, the steadied block fixed in the
physics check, and the plan-set part that is off in the paper's variants."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from cogmodel.cli import main
from cogmodel.geometry.keyframes import probes
from cogmodel.geometry.motion import execute
from cogmodel.geometry.trajectory import TrajectorySettings
from cogmodel.model.variants import PAPER_VARIANTS, PRESETS
from cogmodel.physics import DART, Perception, perceived_stability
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


def problem(i: int):
    return load_problems().problem(i)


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
        assert v.swap(base, plan_set=plain) == PRESETS[base]


@pytest.mark.slow
def test_steadying_gives_problem_14_a_two_hand_probability() -> None:
    variants = [PRESETS[n] for n in ("full", "full-steady")]
    run = run_model([problem(14)], variants)
    assert run.predictions["full"].p_one([1.0])[0, 0] == 1.0
    assert 0.5 < run.predictions["full-steady"].p_one([1.0])[0, 0] < 1.0
