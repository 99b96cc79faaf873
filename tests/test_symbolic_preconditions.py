"""Symbolic preconditions that keep non-plans out of the solution sets: a Fix or Place that carries
passengers may not turn its base (unless every passenger lands at its own target), and no block
is placed onto a tilted one. Hand-made scenes, then the paper's problems (problems/paper.toml)."""

from __future__ import annotations

import math

import pytest

from cogmodel.scene import DEFAULT_PROBLEMS, Block, Pose, Problem, Scene, load_problems
from cogmodel.symbolic import (
    HANDS,
    Held,
    Move,
    Plan,
    PlanningError,
    Status,
    apply,
    legal_moves,
    solve,
    why_not,
    world,
)
from cogmodel.symbolic.state import known_angle

L, R = HANDS
LYING = math.pi / 2
paper = pytest.mark.skipif(not DEFAULT_PROBLEMS.exists(), reason="no problems/paper.toml")


def grasp(obj: str, hand: str = L) -> Move:
    return Move("grasp", obj, hand)


def place(obj: str, support: str, hand: str = L) -> Move:
    return Move("place", obj, hand, support)


def fix(obj: str, support: str, hand: str = L) -> Move:
    return Move("fix", obj, hand, support)


def run(w, moves: list[Move]):
    state = w.start
    for move in moves:
        state, _ = apply(w, state, move)
    return state


def text(plan: Plan) -> str:
    """The plan as the diagnosis report writes it: ``t:Move[+passengers]``, space separated."""
    return " ".join(
        f"{s.t}:{s.move}" + (f"[+{','.join(s.move.carried)}]" if s.move.carried else "")
        for s in plan.steps
    )


def block(name: str, x: float, z: float, angle: float = 0.0) -> Block:
    return Block(name, "grey", Pose(x, z, angle))


def lying_stack(target: tuple[Block, ...]) -> Problem:
    """A lying on the left spot with B standing on it; B's target is elsewhere on the table."""
    initial = Scene("i", (block("A", -0.125, 0.025, LYING), block("B", -0.125, 0.10)))
    return Problem(1, initial, Scene("t", (*target, block("B", 0.0, 0.05))))


def test_fix_that_stands_a_lying_base_up_does_not_carry_its_passenger() -> None:
    w = world(lying_stack((block("A", 0.125, 0.05),)))
    state = run(w, [grasp("A")])
    assert why_not(w, state, fix("A", "table")) == (
        "cannot fix A: it carries B, which would turn with it (A turns by 1.57 rad)"
    )
    with pytest.raises(PlanningError, match="which would turn with it"):
        apply(w, state, fix("A", "table"))
    moves = {str(m) for m in legal_moves(w, state, "efficient")}
    assert "Fix(A, table, handL)" not in moves and "Place(A, table, handL)" in moves
    # Parked on the table the stack stays lying (a Place sets a block down the nearest stable
    # way), so after picking it up again the Fix still turns A.
    state = run(w, [grasp("A"), place("A", "table"), grasp("A")])
    assert known_angle(w, state, w.index["A"]) == pytest.approx(LYING)
    assert why_not(w, state, fix("A", "table")) is not None
    sols = solve(lying_stack((block("A", 0.125, 0.05),)), "all", max_extra_moves=2)
    assert sols.one_hand and sols.two_hand
    assert all(not (s.move.kind == "fix" and s.move.carried) for p in sols.plans for s in p.steps)


def test_fix_that_keeps_the_base_lying_carries_its_passenger() -> None:
    w = world(lying_stack((block("A", 0.125, 0.025, -LYING),)))  # a half turn looks the same
    state = run(w, [grasp("A")])
    assert why_not(w, state, fix("A", "table")) is None
    assert apply(w, state, fix("A", "table"))[1].carried == ("B",)


def test_turning_a_tower_over_is_allowed_when_the_passenger_lands_on_its_target() -> None:
    """A upright with B on top, laid down a quarter turn: B lands lying beside A. That is a Fix
    only if B's target is exactly there (World.rigid_lands)."""
    initial = Scene("i", (block("A", 0.0, 0.05), block("B", 0.0, 0.15)))

    def problem(b_x: float) -> Problem:
        target = Scene("t", (block("A", 0.125, 0.025, LYING), block("B", b_x, 0.025, LYING)))
        return Problem(2, initial, target)

    w = world(problem(0.025))
    assert (w.index["B"], w.index["A"]) in w.rigid_lands
    assert why_not(w, run(w, [grasp("A")]), fix("A", "table")) is None
    w = world(problem(-0.125))
    reason = why_not(w, run(w, [grasp("A")]), fix("A", "table"))
    assert reason is not None and "it carries B, which would turn with it" in reason


def test_mid_plan_state_knows_the_held_blocks_angle() -> None:
    """world_from_scene with a held block: its angle is the scene's (a rebuilt state after a
    fall), so the rule applies to the rest of the plan too."""
    from cogmodel.symbolic import world_from_scene

    p = lying_stack((block("A", 0.125, 0.05),))
    w = world_from_scene(p.initial, p.target, held={R: "A"})
    assert w.start[w.index["A"]] == Held(1, Status.INITIAL)
    assert "would turn with it" in (why_not(w, w.start, fix("A", "table", R)) or "")
    assert why_not(w, w.start, fix("A", "table", L)) == "handL does not hold A"


def leaning_pair(r_x: float = 0.0) -> Problem:
    """B leans on R (R upright), Y on the table; in the target R stands at ``r_x``, B on the
    table and Y on R."""
    t = math.radians(20)
    h = 0.10
    initial = Scene(
        "i",
        (
            block("R", 0.0, 0.05),
            block(
                "B",
                0.025 + h / 2 * math.sin(t) + 0.025 * math.cos(t) + 0.0005,
                h / 2 * math.cos(t) + 0.025 * math.sin(t),
                t,
            ),
            block("Y", -0.125, 0.05),
        ),
    )
    target = Scene("t", (block("R", r_x, 0.05), block("B", 0.125, 0.05), block("Y", r_x, 0.15)))
    return Problem(3, initial, target)


def test_no_place_onto_a_tilted_block() -> None:
    w = world(leaning_pair())
    state = run(w, [grasp("Y")])
    assert why_not(w, state, place("Y", "B")) == "B is tilted: its top is an edge or an end face"
    moves = {str(m) for m in legal_moves(w, state, "all")}
    assert {"Place(Y, table, handL)", "Fix(Y, R, handL)"} <= moves
    assert "Place(Y, B, handL)" not in moves
    # Once a hand has set B down, it is upright or lying, and a block may go on top.
    state = run(w, [grasp("B"), place("B", "table"), grasp("Y")])
    assert why_not(w, state, place("Y", "B")) is None


def test_a_disturbed_block_carries_nothing_and_may_still_be_a_support() -> None:
    """Lifting R knocks B, which leans on it: B's angle is then unknown. It may still take a
    block (the physics layer sees where it lands), but a Fix or Place of B must not carry one
    (the turn might be a quarter)."""
    w = world(leaning_pair(r_x=-0.25))
    state = run(w, [grasp("R"), place("R", "table"), grasp("Y")])
    b = w.index["B"]
    assert state[b].status == Status.UNKNOWN and known_angle(w, state, b) is None
    assert why_not(w, state, place("Y", "B")) is None
    state = run(w, [grasp("R"), place("R", "table"), grasp("Y"), place("Y", "B"), grasp("B")])
    assert why_not(w, state, fix("B", "table")) == (
        "cannot fix B: it carries Y, which would turn with it (B was disturbed: how far it turns "
        "is unknown)"
    )
    assert "cannot place B: it carries Y" in (why_not(w, state, place("B", "table")) or "")


#: Plans of the former solution sets (max_extra_moves=2) that the geometry rejected because a
#: passenger turned with its base (problems 9, 26, 34) or a block went onto B's end face while B
#: leans on R (problem 10): the diagnosis of .helpers/G_report.md, sections Q2 A and G.
NON_PLANS: dict[int, tuple[str, ...]] = {
    9: (
        (
            "1:Grasp(B, handL) 2:Place(B, Y, handL) 3:Grasp(Y, handL)[+B] "
            "4:Fix(Y, R, handL)[+B] 5:Grasp(B, handL) 6:Fix(B, R, handL)"
        ),
        (
            "1:Grasp(B, handL) 2:Place(B, Y, handL) 3:Grasp(Y, handL)[+B] "
            "4:Fix(Y, R, handL)[+B] 5:Grasp(B, handR) 6:Fix(B, R, handR)"
        ),
        (
            "1:Grasp(B, handL) 2:Place(B, Y, handL) 3:Grasp(Y, handR)[+B] "
            "4:Fix(Y, R, handR)[+B] 5:Grasp(B, handL) 6:Fix(B, R, handL)"
        ),
        (
            "1:Grasp(B, handL) 2:Place(B, Y, handL) 3:Grasp(Y, handR)[+B] "
            "4:Fix(Y, R, handR)[+B] 5:Grasp(B, handR) 6:Fix(B, R, handR)"
        ),
        (
            "1:Grasp(Y, handL) 2:Place(Y, B, handL) 3:Grasp(B, handL)[+Y] "
            "4:Fix(B, R, handL)[+Y] 5:Grasp(Y, handL) 6:Fix(Y, R, handL)"
        ),
        (
            "1:Grasp(Y, handL) 2:Place(Y, B, handL) 3:Grasp(B, handL)[+Y] "
            "4:Fix(B, R, handL)[+Y] 5:Grasp(Y, handR) 6:Fix(Y, R, handR)"
        ),
        (
            "1:Grasp(Y, handL) 2:Place(Y, B, handL) 3:Grasp(B, handR)[+Y] "
            "4:Fix(B, R, handR)[+Y] 5:Grasp(Y, handL) 6:Fix(Y, R, handL)"
        ),
        (
            "1:Grasp(Y, handL) 2:Place(Y, B, handL) 3:Grasp(B, handR)[+Y] "
            "4:Fix(B, R, handR)[+Y] 5:Grasp(Y, handR) 6:Fix(Y, R, handR)"
        ),
    ),
    10: (
        (
            "1:Grasp(Y, handL) 2:Place(Y, B, handL) 3:Grasp(B, handL)[+Y] "
            "4:Fix(B, R, handL)[+Y] 5:Grasp(Y, handL) 6:Fix(Y, B, handL)"
        ),
        (
            "1:Grasp(Y, handL) 2:Place(Y, B, handL) 3:Grasp(B, handL)[+Y] "
            "4:Fix(B, R, handL)[+Y] 5:Grasp(Y, handR) 6:Fix(Y, B, handR)"
        ),
        (
            "1:Grasp(Y, handL) 2:Place(Y, B, handL) 3:Grasp(B, handR)[+Y] "
            "4:Fix(B, R, handR)[+Y] 5:Grasp(Y, handL) 6:Fix(Y, B, handL)"
        ),
        (
            "1:Grasp(Y, handL) 2:Place(Y, B, handL) 3:Grasp(B, handR)[+Y] "
            "4:Fix(B, R, handR)[+Y] 5:Grasp(Y, handR) 6:Fix(Y, B, handR)"
        ),
    ),
    26: (
        (
            "1:Grasp(R, handL) 2:Grasp(Y, handR)[+B] 3:Fix(R, table, handL) "
            "3:Fix(Y, R, handR)[+B] 4:Grasp(B, handL) 5:Fix(B, Y, handL)"
        ),
        (
            "1:Grasp(R, handL) 2:Grasp(Y, handR)[+B] 3:Fix(R, table, handL) "
            "3:Fix(Y, R, handR)[+B] 4:Grasp(B, handR) 5:Fix(B, Y, handR)"
        ),
        (
            "1:Grasp(Y, handL) 2:Grasp(R, handR)[+B] 3:Fix(R, table, handR)[+B] "
            "4:Grasp(B, handR) 5:Fix(Y, R, handL) 5:Fix(B, Y, handR)"
        ),
        (
            "1:Grasp(Y, handL) 2:Place(Y, table, handL) 2:Grasp(R, handR)[+B] "
            "3:Fix(R, table, handR)[+B] 4:Grasp(B, handL) 4:Grasp(Y, handR) "
            "5:Fix(B, Y, handL) 5:Fix(Y, R, handR)"
        ),
        (
            "1:Grasp(Y, handL) 2:Place(Y, table, handL) 2:Grasp(R, handR)[+B] "
            "3:Grasp(Y, handL) 3:Fix(R, table, handR)[+B] 4:Grasp(B, handR) "
            "5:Fix(Y, R, handL) 5:Fix(B, Y, handR)"
        ),
        (
            "1:Grasp(B, handL) 1:Grasp(R, handR) 2:Place(B, Y, handL) 3:Grasp(Y, handL)[+B] "
            "4:Fix(Y, R, handL)[+B] 4:Fix(R, table, handR) 5:Grasp(B, handL) "
            "6:Fix(B, Y, handL)"
        ),
        (
            "1:Grasp(B, handL) 1:Grasp(R, handR) 2:Place(B, Y, handL) 3:Grasp(Y, handL)[+B] "
            "4:Fix(Y, R, handL)[+B] 4:Fix(R, table, handR) 5:Grasp(B, handR) "
            "6:Fix(B, Y, handR)"
        ),
        (
            "1:Grasp(B, handL) 1:Grasp(Y, handR) 2:Place(B, R, handL) 3:Grasp(R, handL)[+B] "
            "4:Fix(R, table, handL)[+B] 5:Grasp(B, handL) 6:Fix(B, Y, handL) "
            "6:Fix(Y, R, handR)"
        ),
        (
            "1:Grasp(B, handL) 2:Place(B, R, handL) 3:Grasp(Y, handL) 3:Grasp(R, handR)[+B] "
            "4:Fix(R, table, handR)[+B] 5:Grasp(B, handR) 6:Fix(Y, R, handL) "
            "6:Fix(B, Y, handR)"
        ),
        (
            "1:Grasp(B, handL) 2:Place(B, Y, handL) 3:Grasp(R, handL) 3:Grasp(Y, handR)[+B] "
            "4:Fix(R, table, handL) 4:Fix(Y, R, handR)[+B] 5:Grasp(B, handL) "
            "6:Fix(B, Y, handL)"
        ),
        (
            "1:Grasp(B, handL) 2:Place(B, Y, handL) 3:Grasp(R, handL) 3:Grasp(Y, handR)[+B] "
            "4:Fix(R, table, handL) 4:Fix(Y, R, handR)[+B] 5:Grasp(B, handR) "
            "6:Fix(B, Y, handR)"
        ),
        (
            "1:Grasp(R, handL) 2:Place(R, table, handL) 2:Grasp(Y, handR)[+B] "
            "3:Grasp(R, handL) 4:Fix(R, table, handL) 4:Fix(Y, R, handR)[+B] "
            "5:Grasp(B, handL) 6:Fix(B, Y, handL)"
        ),
        (
            "1:Grasp(R, handL) 2:Place(R, table, handL) 2:Grasp(Y, handR)[+B] "
            "3:Grasp(R, handL) 4:Fix(R, table, handL) 4:Fix(Y, R, handR)[+B] "
            "5:Grasp(B, handR) 6:Fix(B, Y, handR)"
        ),
        (
            "1:Grasp(Y, handL) 2:Grasp(R, handR)[+B] 3:Fix(R, table, handR)[+B] "
            "4:Grasp(B, handR) 5:Fix(Y, R, handL) 5:Place(B, table, handR) "
            "6:Grasp(B, handL) 7:Fix(B, Y, handL)"
        ),
        (
            "1:Grasp(Y, handL) 2:Grasp(R, handR)[+B] 3:Fix(R, table, handR)[+B] "
            "4:Grasp(B, handR) 5:Fix(Y, R, handL) 5:Place(B, table, handR) "
            "6:Grasp(B, handR) 7:Fix(B, Y, handR)"
        ),
    ),
    34: (
        (
            "1:Grasp(Y, handL)[+R] 2:Fix(Y, table, handL)[+R] 3:Grasp(R, handL) "
            "4:Fix(R, table, handL)"
        ),
        (
            "1:Grasp(Y, handL)[+R] 2:Fix(Y, table, handL)[+R] 3:Grasp(R, handR) "
            "4:Fix(R, table, handR)"
        ),
    ),
}


@pytest.fixture(scope="module")
def problems():
    return load_problems()


@paper
def test_the_diagnosed_non_plans_are_gone(problems) -> None:
    assert sum(len(v) for v in NON_PLANS.values()) == 29
    for pid, bad in NON_PLANS.items():
        p = problems.problem(pid)
        for which in ("efficient", "all"):
            found = {text(x) for x in solve(p, which, max_extra_moves=2).plans}
            assert not found & set(bad), (pid, which)


@paper
def test_the_paper_examples_give_clear_reasons(problems) -> None:
    w = world(problems.problem(34))  # Y lies under R; Y's target is upright
    state, full = apply(w, w.start, grasp("Y"))
    assert full.carried == ("R",)
    assert why_not(w, state, fix("Y", "table")) == (
        "cannot fix Y: it carries R, which would turn with it (Y turns by 1.57 rad)"
    )
    w = world(problems.problem(9))  # B put on Y, then Y fixed leaning on R
    state = run(w, [grasp("B"), place("B", "Y"), grasp("Y")])
    assert why_not(w, state, fix("Y", "R")) == (
        "cannot fix Y: it carries B, which would turn with it (Y turns by 0.56 rad)"
    )
    w = world(problems.problem(10))  # B leans on R
    state = run(w, [grasp("Y")])
    assert why_not(w, state, place("Y", "B")) == "B is tilted: its top is an edge or an end face"
    w = world(problems.problem(8))  # R and B lean on each other: Grasp(B) knocks R over
    state = run(w, [grasp("B"), place("B", "R"), grasp("R")])
    assert "it carries B, which would turn with it (R was disturbed" in (
        why_not(w, state, fix("R", "table")) or ""
    )


#: Paper problems with a single block to move: no two-hand solution.
ONE_BLOCK = {2, 4, 5, 14, 21}


@paper
def test_every_problem_keeps_both_classes_of_efficient_solution(problems) -> None:
    for p in problems.problems:
        sols = solve(p, "efficient", max_extra_moves=2)
        assert sols.stats.complete and sols.one_hand, p.id
        assert bool(sols.two_hand) == (p.id not in ONE_BLOCK), p.id
