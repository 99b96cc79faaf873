"""The symbolic planner on hand-made problems: moves, schedules, uniqueness, search, errors."""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cogmodel.scene import Block, Pose, Problem, Scene
from cogmodel.symbolic import (
    FIXED,
    HANDS,
    Budget,
    Held,
    Move,
    PlanningError,
    Resting,
    Status,
    applicable,
    apply,
    canonical,
    is_goal,
    legal_moves,
    linearize,
    mirrored,
    replay,
    schedule,
    shortest_length,
    solve,
    world,
    world_from_scene,
)
from cogmodel.symbolic.examples import (
    figure3_problem,
    swap_problem,
    tower_problem,
    towers_scene,
)
from cogmodel.symbolic.search import moves_left
from cogmodel.symbolic.state import symmetric_key

L, R = HANDS


def grasp(obj: str, hand: str) -> Move:
    return Move("grasp", obj, hand)


def place(obj: str, support: str, hand: str) -> Move:
    return Move("place", obj, hand, support)


def fix(obj: str, support: str, hand: str) -> Move:
    return Move("fix", obj, hand, support)


FIG3B = [grasp("R", L), grasp("Y", R), fix("Y", "B", R), fix("R", "Y", L)]


def times(plan) -> list[tuple[int, str]]:
    return [(s.t, str(s.move)) for s in plan.steps]


def test_figure3b_two_hand_plan_has_makespan_2() -> None:
    w = world(figure3_problem())
    plan = schedule(w, FIG3B)
    assert plan.makespan == 2
    assert times(plan) == [
        (1, "Grasp(R, handL)"),
        (1, "Grasp(Y, handR)"),
        (2, "Fix(R, Y, handL)"),
        (2, "Fix(Y, B, handR)"),
    ]
    assert not plan.one_hand
    # R was lifted off Y by the other hand at the same time: it does not ride along.
    assert plan.multi_block_moves == 0
    assert plan in solve(figure3_problem()).plans


def test_one_hand_plan_gets_one_move_per_timestamp() -> None:
    w = world(figure3_problem())
    moves = [
        grasp("R", R),
        place("R", "table", R),
        grasp("Y", R),
        fix("Y", "B", R),
        grasp("R", R),
        fix("R", "Y", R),
    ]
    plan = schedule(w, moves)
    assert [s.t for s in plan.steps] == [1, 2, 3, 4, 5, 6]
    assert plan.one_hand and plan.hands == (R,)
    # Canonical form uses the first hand; the mirror gives back the right hand.
    assert canonical(plan, w.hands).hands == (L,)
    assert mirrored(canonical(plan, w.hands)) == plan


def test_fix_needs_the_support_fixed_first() -> None:
    w = world(figure3_problem())
    state, _ = apply(w, w.start, grasp("R", L))
    assert not applicable(w, state, fix("R", "Y", L))  # Y is not final yet
    with pytest.raises(PlanningError, match="target support Y is not fixed"):
        apply(w, state, fix("R", "Y", L))


def test_grasp_carries_the_blocks_on_top() -> None:
    w = world(figure3_problem())
    _, move = apply(w, w.start, grasp("Y", L))
    assert move.carried == ("R",)
    plan = schedule(w, [grasp("Y", L), fix("Y", "B", L), grasp("R", L), fix("R", "Y", L)])
    assert plan.multi_block_moves == 1
    assert plan.steps[1].move.carried == ("R",)  # the Fix that ends the transport


def test_placing_onto_a_block_then_grasping_it_is_strictly_later() -> None:
    """X placed onto B, then B grasped by the other hand: X rides along, so not simultaneous."""
    w = world(figure3_problem())
    plan = schedule(
        w,
        [
            grasp("R", L),
            place("R", "Y", L),
            grasp("Y", R),
            fix("Y", "B", R),
            grasp("R", L),
            fix("R", "Y", L),
        ],
    )
    assert [s.t for s in plan.steps] == [1, 2, 3, 4, 5, 6]
    assert plan.steps[2].move.carried == ("R",)


def test_freed_place_is_taken_strictly_after_the_grasp() -> None:
    """A block grasped off a support is still there at the end of its grasp: the other hand
    cannot put a block in its place at the same time."""
    initial = towers_scene("mid", {0.0: ["S", "X"], 0.125: ["Z"]})
    target = Scene(
        "goal",
        (
            Block("S", "grey", Pose(0.0, 0.05)),
            Block("Z", "grey", Pose(0.0, 0.15)),
            Block("X", "grey", Pose(-0.125, 0.05)),
        ),
    )
    w = world_from_scene(initial, target, held={R: "Z"})
    plan = schedule(w, [grasp("X", L), fix("Z", "S", R), fix("X", "table", L)])
    assert times(plan) == [
        (1, "Grasp(X, handL)"),
        (2, "Fix(X, table, handL)"),
        (2, "Fix(Z, S, handR)"),
    ]


def _bridge_world(on_deck: bool):
    """Bridge D lying across piers P and S (with W standing on it if ``on_deck``), Y on the
    table, Q in handL from the start."""
    blocks = [
        Block("P", "grey", Pose(-0.03, 0.05)),
        Block("S", "grey", Pose(0.03, 0.05)),
        Block("D", "grey", Pose(0.0, 0.125, math.pi / 2)),
        Block("Y", "grey", Pose(-0.2, 0.05)),
        Block("Q", "grey", Pose(0.2, 0.05)),
    ]
    xs = {"P": -0.125, "S": 0.0, "D": 0.125, "Y": -0.25, "Q": 0.25}
    if on_deck:
        blocks.append(Block("W", "grey", Pose(0.0, 0.2)))
        xs["W"] = 0.3
    target = Scene("apart", tuple(Block(n, "grey", Pose(x, 0.05)) for n, x in xs.items()))
    return world_from_scene(Scene("bridge", tuple(blocks)), target, held={L: "Q"})


@pytest.mark.parametrize("place_first", [True, False])
@pytest.mark.parametrize("onto", ["D", "W"])
def test_placing_onto_a_block_the_other_hands_grasp_knocks_is_strict(
    place_first: bool, onto: str
) -> None:
    """Pulling pier P from under bridge D disturbs D and shakes W on it; Y put onto D (or W) by
    the other hand at the same timestamp would land before or after the knock, depending on the
    order -- so the two are strictly ordered, as in the sequence."""
    w = _bridge_world(on_deck=onto == "W")
    assert w.start[w.index["D"]] == Resting(("P", "S"), Status.INITIAL)
    pull, put = grasp("P", L), place("Y", onto, R)
    first, second = (put, pull) if place_first else (pull, put)
    plan = schedule(w, [grasp("Y", R), place("Q", "table", L), first, second])
    assert times(plan)[2:] == [(2, str(first)), (3, str(second))]
    assert linearize(w, plan)[2:] == [first, second]


@pytest.mark.parametrize("hands", [(L, R), (R, L)])
@pytest.mark.parametrize("y_listed_first", [True, False])
def test_a_timestamp_is_read_as_the_plan_meant_whichever_hand_makes_which_move(
    hands: tuple[str, str], y_listed_first: bool
) -> None:
    """Grasp(Y) from under bridge B beside Grasp(B): taken Y first, pulling the pier would
    disturb B; the plan means B held while Y leaves it. Every listing and hand assignment reads
    it so (found by bound-4 plans of problem 26 whose mirror images no longer replayed after a
    fall, which stopped `cogmodel multiverse`)."""
    initial = Scene(
        "bridge",
        (
            Block("Y", "grey", Pose(-0.03, 0.05)),
            Block("R", "grey", Pose(0.03, 0.05)),
            Block("B", "grey", Pose(0.0, 0.125, math.pi / 2)),
        ),
    )
    xs = {"Y": -0.125, "R": 0.0, "B": 0.125}
    target = Scene("apart", tuple(Block(n, "grey", Pose(x, 0.05)) for n, x in xs.items()))
    w = world_from_scene(initial, target)
    assert set(w.start[w.index["B"]].supports) == {"R", "Y"}
    moves = [grasp("Y", hands[0]), grasp("B", hands[1])]
    done = replay(w, w.start, [moves if y_listed_first else moves[::-1]])
    assert done.failure is None
    state = done.state
    assert state[w.index["B"]] == Held(w.hands.index(hands[1]), Status.INITIAL)
    assert state[w.index["Y"]] == Held(w.hands.index(hands[0]), Status.INITIAL)


def test_sequences_differing_in_simultaneous_order_are_the_same_solution() -> None:
    w = world(swap_problem())
    a = schedule(w, [grasp("R", L), grasp("Y", R), fix("R", "table", L), fix("Y", "table", R)])
    b = schedule(w, [grasp("Y", R), grasp("R", L), fix("Y", "table", R), fix("R", "table", L)])
    assert a == b and a.makespan == 2


def test_blue_is_fixed_from_the_start_and_never_moves() -> None:
    p = swap_problem()
    w = world(p)
    assert w.start[w.index["B"]] == FIXED
    sols = solve(p)
    assert sols.stats.complete
    assert all(s.move.obj != "B" for plan in sols.plans for s in plan.steps)
    assert sols.min_s(one_hand=True) == 6 and sols.min_s(one_hand=False) == 2


def test_mirrors_are_one_solution_and_one_hand_plans_use_the_first_hand() -> None:
    sols = solve(figure3_problem())
    keys = {p.steps for p in sols.plans}
    assert all(mirrored(p).steps not in keys for p in sols.two_hand)
    assert all(p.hands == (L,) for p in sols.one_hand)


def _replays(p: Problem, plan_set: str) -> None:
    w = world(p)
    for plan in solve(p, plan_set).plans:
        assert canonical(schedule(w, linearize(w, plan)), w.hands) == plan


def test_every_solution_replays_and_reschedules_to_itself() -> None:
    _replays(figure3_problem(), "all")
    _replays(swap_problem(), "efficient")


@pytest.mark.slow
def test_every_solution_of_the_swap_replays() -> None:
    _replays(swap_problem(), "all")


def test_efficient_set_is_a_subset_of_all_and_only_places_when_fix_is_blocked() -> None:
    p = figure3_problem()
    eff, every = solve(p, "efficient"), solve(p, "all")
    assert {x.steps for x in eff.plans} < {x.steps for x in every.plans}
    w = world(p)
    for plan in eff.plans:
        state = w.start
        for move in linearize(w, plan):
            if move.kind == "place":
                assert not applicable(
                    w, state, fix(move.obj, w.fix_support(w.index[move.obj]), move.hand)
                )
            state, _ = apply(w, state, move)


def test_whole_tower_moved_at_once_is_fixed_with_its_base() -> None:
    initial = towers_scene("a", {-0.125: ["A", "B"]})
    target = towers_scene("b", {0.125: ["A", "B"]})
    sols = solve(Problem(1, initial, target))
    best = sols.plans[0]
    assert times(best) == [(1, "Grasp(A, handL)"), (2, "Fix(A, table, handL)")]
    assert best.multi_block_moves == 1 and best.steps[0].move.carried == ("B",)


def test_blocks_leaning_on_each_other() -> None:
    """Problem 7/8 style: R and B lean on each other. Each is fixed against the other; grasping
    one disturbs the other unless the other hand takes it at the same time."""
    h = 0.10
    t = math.radians(20)
    r = Block("R", "red", Pose(-0.03, h / 2 * math.cos(t), -t))
    b = Block("B", "blue", Pose(0.03, h / 2 * math.cos(t), t))
    tent = Scene("tent", (r, b))
    flat = towers_scene("flat", {-0.125: ["R"], 0.125: ["B"]})
    build, undo = Problem(7, flat, tent), Problem(8, tent, flat)
    w = world(build)
    assert w.target_supports[w.index["R"]] == ("table", "B")
    assert w.target_supports[w.index["B"]] == ("table", "R")
    assert solve(build).min_s(one_hand=True) == 4
    undone = solve(undo)
    assert undone.min_s(one_hand=False) == 2
    assert times(undone.two_hand[0])[:2] == [
        (1, "Grasp(B, handL)"),
        (1, "Grasp(R, handR)"),
    ] or times(undone.two_hand[0])[:2] == [(1, "Grasp(R, handL)"), (1, "Grasp(B, handR)")]


def test_mid_plan_state_from_a_scene_with_a_held_block() -> None:
    p = figure3_problem()
    w = world_from_scene(p.initial, p.target, held={L: "R"})
    state = w.start
    for move in FIG3B[1:]:
        state, _ = apply(w, state, move)
    assert all(e == FIXED for e in state)


def test_unreachable_targets_are_clear_errors() -> None:
    p = figure3_problem()
    extra = Scene("t", (*p.target.blocks, Block("G", "green", Pose(0.125, 0.05))))
    with pytest.raises(PlanningError, match="G are not in the initial scene"):
        world_from_scene(p.initial, extra)
    with pytest.raises(PlanningError, match="rests on held block 'Y'"):
        world_from_scene(p.target, p.target, held={R: "Y"}, fixed={"B", "R"})
    with pytest.raises(PlanningError, match="unknown plan set"):
        solve(p, "some")  # type: ignore[arg-type]


def test_budget_stops_with_a_clear_message() -> None:
    sols = solve(swap_problem(), "all", budget=Budget(nodes=500))
    assert not sols.stats.complete
    assert "node budget of 500 exhausted" in sols.stats.message
    assert "complete" in sols.stats.message
    assert sols.plans  # what was found so far is kept


def test_mcts_is_seeded_and_finds_the_optimum() -> None:
    p = figure3_problem()
    a = solve(p, method="mcts", seed=3, budget=Budget(iterations=300))
    b = solve(p, method="mcts", seed=3, budget=Budget(iterations=300, seconds=119))
    assert [x.steps for x in a.plans] == [x.steps for x in b.plans]
    assert a.plans[0].makespan == 2


def test_mcts_matches_bfs_optimum_on_a_five_block_problem() -> None:
    p = tower_problem(5)
    w = world(p)
    best, _ = shortest_length(w, "efficient")
    found = solve(p, "efficient", method="mcts", seed=0, budget=Budget(iterations=1500))
    assert min(len(x.steps) for x in found.plans) == best


def test_an_eight_move_one_hand_plan_has_makespan_8() -> None:
    """Fig. 3C's plan parks both blocks first. Its Fix(R, Y) while Y is still on the table is not
    allowed here (Y is not final), so Y is fixed before R is picked up again."""
    w = world(figure3_problem())
    moves = [
        grasp("R", R),
        place("R", "table", R),
        grasp("Y", R),
        place("Y", "table", R),
        grasp("Y", R),
        fix("Y", "B", R),
        grasp("R", R),
        fix("R", "Y", R),
    ]
    plan = schedule(w, moves)
    assert plan.makespan == 8 and plan.one_hand


# Derandomized: the same 40 walks in every run (a random run found the bug of the test below).
@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10**6),
    plan_set=st.sampled_from(["efficient", "all"]),
    fix_rule=st.sampled_from(["final", "relative"]),
)
def test_random_solutions_schedule_consistently(seed: int, plan_set: str, fix_rule: str) -> None:
    """Random walks to the goal on a 4-block problem: no hand or block does two things at one
    timestamp, one-hand plans are sequential, and the schedule survives a replay."""
    rng = random.Random(seed)
    w = world(tower_problem(4), fix_rule=fix_rule)  # type: ignore[arg-type]
    state, moves, seen = w.start, [], {symmetric_key(w.start)}
    while not is_goal(state) and len(moves) < 40:
        options = [
            (m, nxt)
            for m in legal_moves(w, state, plan_set)  # type: ignore[arg-type]
            if symmetric_key(nxt := apply(w, state, m)[0]) not in seen
        ]
        if not options:
            return
        fixes = [o for o in options if o[0].kind == "fix"]
        move, state = rng.choice(fixes if fixes and rng.random() < 0.7 else options)
        seen.add(symmetric_key(state))
        moves.append(move)
    if not is_goal(state):
        return
    plan = schedule(w, moves)
    per_t: dict[int, list] = {}
    for s in plan.steps:
        per_t.setdefault(s.t, []).append(s.move)
    for t, ms in per_t.items():
        assert len({m.hand for m in ms}) == len(ms), t
        touched = [b for m in ms for b in (m.obj, *m.carried)]
        assert len(set(touched)) == len(touched), t
    assert sorted(per_t) == list(range(1, plan.makespan + 1))
    if plan.one_hand:
        assert plan.makespan == len(moves)
    assert schedule(w, linearize(w, plan)) == plan


FIG3C = [
    grasp("R", R),
    place("R", "table", R),
    grasp("Y", R),
    place("Y", "table", R),
    grasp("R", R),
    fix("R", "Y", R),
    grasp("Y", R),
    fix("Y", "B", R),
]
FIG3D = [grasp("R", R), fix("R", "Y", R), grasp("Y", R), fix("Y", "B", R)]


def test_relative_fix_rule_accepts_the_plans_of_figure_3c_and_3d() -> None:
    p = figure3_problem()
    strict, paper = world(p), world(p, fix_rule="relative")
    c, d = schedule(paper, FIG3C), schedule(paper, FIG3D)
    assert c.makespan == 8 and c.one_hand
    assert d.makespan == 4 and d.multi_block_moves == 1
    assert d.steps[2].move.carried == ("R",)  # R, fixed on Y, rides along with Y
    assert schedule(paper, FIG3B).makespan == 2
    with pytest.raises(PlanningError, match="target support Y is not fixed"):
        schedule(strict, FIG3D)
    sols = solve(p, "efficient", fix_rule="relative")
    assert canonical(d, paper.hands) in sols.one_hand
    with pytest.raises(PlanningError, match="unknown fix rule"):
        world(p, fix_rule="loose")  # type: ignore[arg-type]


def test_relative_rule_keeps_a_fixed_block_from_being_grasped() -> None:
    w = world(figure3_problem(), fix_rule="relative")
    state = w.start
    for move in FIG3D[:2]:
        state, _ = apply(w, state, move)
    assert not applicable(w, state, grasp("R", L))


def test_extra_move_bound_keeps_each_class_near_its_shortest() -> None:
    """max_extra_moves caps one-hand and two-hand solutions at their own shortest + N moves
    (a short two-hand plan never removes the one-hand ones); None is the paper's rule."""
    problem = swap_problem()
    unbounded = solve(problem, "all")
    bounded = solve(problem, "all", max_extra_moves=2)
    assert bounded.stats.complete
    for one_hand in (True, False):
        every = [p for p in unbounded.plans if p.one_hand == one_hand]
        shortest = min(len(p.steps) for p in every)
        kept = {p for p in bounded.plans if p.one_hand == one_hand}
        assert kept == {p for p in every if len(p.steps) <= shortest + 2}
    assert len(bounded.plans) < len(unbounded.plans)


def test_the_schedule_of_a_relative_fix_walk_replays() -> None:
    """A walk a random run found (relative Fix rule): b0, fixed on b1, still carries b2 when b2
    is grasped off it, so Grasp(b1) may not come before that grasp (it would carry b2 along);
    it used to be scheduled two timestamps earlier, and the replay failed at t=7."""
    check = test_random_solutions_schedule_consistently.hypothesis.inner_test
    check(seed=5957, plan_set="all", fix_rule="relative")


@pytest.mark.parametrize("fix_rule", ["final", "relative"])
def test_moves_left_never_exceeds_the_moves_a_walk_still_makes(fix_rule: str) -> None:
    """The enumeration prunes with moves_left; an overestimate would drop solutions. Random walks
    that reach the goal (towers: passengers that land fixed with their carrier) check it."""
    w = world(tower_problem(4), fix_rule=fix_rule)  # type: ignore[arg-type]
    reached = 0
    for seed in range(60):
        rng = random.Random(seed)
        states, seen = [w.start], {symmetric_key(w.start)}
        while not is_goal(states[-1]) and len(states) < 40:
            options = [
                (m, nxt)
                for m in legal_moves(w, states[-1], "all")
                if symmetric_key(nxt := apply(w, states[-1], m)[0]) not in seen
            ]
            if not options:
                break
            fixes = [o for o in options if o[0].kind == "fix"]
            states.append(rng.choice(fixes if fixes and rng.random() < 0.7 else options)[1])
            seen.add(symmetric_key(states[-1]))
        if is_goal(states[-1]):
            reached += 1
            for k, state in enumerate(states):
                assert moves_left(w, state) <= len(states) - 1 - k
    assert reached >= 10
    assert moves_left(w, w.start) == 4  # b0 and b2 on the table; b1, b3 could ride along
