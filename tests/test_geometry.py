"""The geometric solver: reach, limits, grasp frames, collision avoidance, effort, infeasibility."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogmodel.geometry import GeometrySettings, advance, execute, initial_state, robot, with_scene
from cogmodel.geometry.frames import hand_goal
from cogmodel.geometry.ik import solve_ik
from cogmodel.geometry.keyframes import probes
from cogmodel.geometry.robot import hand_rotation
from cogmodel.scene import Block, Pose, Problem, Scene
from cogmodel.symbolic.examples import figure3_problem, swap_problem
from cogmodel.symbolic.plan import Move, Plan, Step

ARMS = ("handL", "handR")


def plan_of(problem: Problem, timestamps: list[list[Move]]) -> Plan:
    steps = tuple(Step(t, m) for t, ms in enumerate(timestamps, start=1) for m in ms)
    return Plan(problem.id, steps)


def g(obj, hand):
    return Move("grasp", obj, hand)


def fix(obj, sup, hand):
    return Move("fix", obj, hand, sup)


def place(obj, sup, hand):
    return Move("place", obj, hand, sup)


@pytest.fixture(scope="module")
def fig3_two():
    p = figure3_problem()
    plan = plan_of(
        p, [[g("R", "handL"), g("Y", "handR")], [fix("Y", "B", "handR"), fix("R", "Y", "handL")]]
    )
    return p, plan, execute(plan, p)


@pytest.fixture(scope="module")
def swap_one():
    p = swap_problem()
    plan = plan_of(
        p,
        [
            [g("R", "handR")],
            [place("R", "table", "handR")],
            [g("Y", "handR")],
            [fix("Y", "table", "handR")],
            [g("R", "handR")],
            [fix("R", "table", "handR")],
        ],
    )
    return p, plan, execute(plan, p)


@pytest.mark.parametrize("arm", ARMS)
def test_every_spot_and_tower_top_is_reachable_upright_lying_and_tilted(arm):
    table = Scene("t", ()).table
    for x in table.spots:
        # a lying block on the table, an upright one, and the top block of a 3-block tower
        for z in (0.025, 0.05, 0.25):
            for phi in (0.0, 0.5, -0.5):
                res = solve_ik(arm, np.array([x, 0.0, z]), hand_rotation(phi))
                assert res.ok, (arm, x, z, phi, res.position_error)


@pytest.mark.parametrize("arm", ARMS)
def test_free_table_places_are_reachable_with_an_upright_hand(arm):
    for x in np.linspace(-0.275, 0.275, 12):
        res = solve_ik(arm, np.array([x, 0.0, 0.025]), hand_rotation(0.0))
        assert res.ok, (arm, x)


def test_ik_meets_its_goal_in_forward_kinematics():
    rob = robot()
    goal = np.array([0.07, 0.0, 0.12])
    res = solve_ik("handL", goal, hand_rotation(0.4))
    q = rob.home()
    q[rob.arm_dofs("handL")] = res.q
    p, rot = rob.hand_pose(q, "handL")
    assert np.linalg.norm(p - goal) < 1e-4
    # the closing axis is along world y (either sign: the fingers are alike)
    assert abs(abs(rot[1, 1]) - 1.0) < 1e-3


@pytest.mark.parametrize("arm", ARMS)
def test_kinematics_along_a_path_is_darts_at_every_step(arm):
    """The numpy chain that trajectory iterates use gives DART's poses and Jacobians, over the
    whole joint range (both yaw signs, wrist flips), fingers and the other arm anywhere."""
    rob = robot()
    rng = np.random.default_rng(3)
    Q = rob.lower + (rob.upper - rob.lower) * rng.random((64, rob.n))
    got = rob.kinematics_along(Q, arm)
    for t, q in enumerate(Q):
        for mine, dart in zip(got, rob.kinematics(q, arm), strict=True):
            np.testing.assert_allclose(mine[t], dart, rtol=0, atol=1e-14)
    assert [a.shape for a in got] == [(64, 3), (64, 3, 3), (64, 3, 6), (64, 3, 6)]


def test_plans_are_feasible_and_keep_joint_and_velocity_limits(fig3_two, swap_one):
    rob = robot()
    for _, _, motion in (fig3_two, swap_one):
        assert motion.feasible, motion.reason
        q = motion.trajectory
        assert np.all(q >= rob.lower - 1e-6) and np.all(q <= rob.upper + 1e-6)
        dt = GeometrySettings().trajectory.dt
        speed = np.abs(np.diff(q, axis=0)) / dt
        assert np.all(speed <= rob.velocity + 1e-4)


def test_hand_is_at_the_grasp_frame_when_grasping(swap_one):
    problem, plan, _ = swap_one
    state = initial_state(problem)
    out = advance(state, plan.at(1), problem)
    assert out.feasible
    q = np.array(out.state.q)
    p, _ = robot().hand_pose(q, "handR")
    grasp = out.state.grasp("handR")
    assert grasp is not None and grasp.obj == "R"
    # the grasp centre lies on the block's long axis, within 1 mm (the SCP tolerance)
    block = problem.initial.block("R")
    rel = dict(grasp.held)["R"]
    assert abs(rel.x) < 1e-3 and abs(abs(rel.z) - 0.03) < 0.031
    hand = out.state.hand("handR")
    goal, _ = hand_goal(hand)
    assert np.linalg.norm(p - goal) < 1e-3
    assert abs(p[1]) < 1e-3 and abs(block.pose.x - p[0]) < 1e-3


def test_effort_of_a_plan_exceeds_that_of_its_prefixes(swap_one):
    problem, plan, motion = swap_one
    assert motion.effort > 0 and motion.work > 0
    for t in range(1, plan.makespan):
        prefix = Plan(plan.problem, tuple(s for s in plan.steps if s.t <= t))
        m = execute(prefix, problem)
        assert m.feasible
        assert m.effort < motion.effort
        assert m.work < motion.work


def test_configurations_follow_the_plan(fig3_two):
    problem, _, motion = fig3_two
    assert len(motion.configurations) == 2
    assert motion.held == (frozenset({"R", "Y"}), frozenset())
    final = motion.configurations[-1]
    for b in problem.target.blocks:
        got = final.block(b.name).pose
        assert math.hypot(got.x - b.pose.x, got.z - b.pose.z) < 1e-6


def test_a_hand_is_routed_around_a_block_in_its_way():
    # Carry a block from the left spot to the right spot over a tall tower in the middle.
    h, w = 0.10, 0.05
    blocks = (
        Block("R", "red", Pose(-0.125, h / 2)),
        Block("B", "blue", Pose(0.0, h / 2)),
        Block("G", "green", Pose(0.0, 1.5 * h)),
    )
    start = Scene("s", blocks)
    target = start.with_poses({"R": Pose(0.125, h / 2)}, id="t")
    problem = Problem(9001, start, target)
    plan = plan_of(problem, [[g("R", "handL")], [fix("R", "table", "handL")]])
    motion = execute(plan, problem)
    assert motion.feasible, motion.reason
    tower = [start.block("B").corners(), start.block("G").corners()]
    r = motion.blocks["R"]
    for pose in r:
        corners = start.block("R").moved(Pose(*pose)).corners()
        for c in tower:
            # separated along x or above the tower top (0.2 m) within 1 mm
            apart = corners[:, 0].max() <= c[:, 0].min() + 1e-3 or corners[:, 0].min() >= (
                c[:, 0].max() - 1e-3
            )
            assert apart or corners[:, 1].min() >= c[:, 1].max() - 1e-3
    assert r[:, 1].max() > 0.2 + w / 2  # it went over the tower
    palm_hits = []
    for pose in motion.hands["handL"]:
        palm = probes(Pose(*pose))[0][0]
        palm_hits.append(abs(palm[0]) < w / 2 and palm[1] < 0.2)
    assert not any(palm_hits)


def test_unreachable_and_illegal_moves_are_infeasible_with_a_reason():
    p = swap_problem()
    far = Problem(
        9002, p.initial, p.target.with_poses({"R": Pose(0.9, 0.05)}, id="far")
    )  # a target out of reach
    m = execute(plan_of(far, [[g("R", "handL")], [fix("R", "table", "handL")]]), far)
    assert not m.feasible and m.failed_at == 2 and m.reason
    # releasing what the hand does not hold
    m = execute(plan_of(p, [[fix("R", "table", "handL")]]), p)
    assert not m.feasible and "does not hold" in m.reason
    assert m.failed_at == 1 and m.configurations == ()


def test_with_scene_moves_free_blocks_but_not_held_ones(fig3_two):
    problem, plan, _ = fig3_two
    out = advance(initial_state(problem), plan.at(1), problem)
    settled = out.state.scene.with_poses({"B": Pose(0.05, 0.025, math.pi / 2), "R": Pose(0, 0)})
    state = with_scene(out.state, settled)
    assert state.scene.block("B").pose == Pose(0.05, 0.025, math.pi / 2)
    assert state.scene.block("R").pose == out.state.scene.block("R").pose


def test_motion_command_prints_json_and_draws_keyframes(tmp_path, capsys):
    import json

    from cogmodel.cli import main

    png = tmp_path / "plan.png"
    assert main(["motion", "2", "--json", "--png", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] is True and out["reason"] == ""
    assert out["effort"] > 0 and out["work"] > 0 and out["steps"] == 40
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # bad input: one line naming the option, exit status 2
    assert main(["motion", "2", "--plan", "min-two-hand"]) == 2
    assert "--plan" in capsys.readouterr().err


def test_segment_carries_its_effort_so_a_cached_segment_costs_nothing_more(swap_one):
    from cogmodel.geometry.effort import trajectory_effort

    problem, plan, _ = swap_one
    out = advance(initial_state(problem), plan.at(1), problem)
    seg = out.segment
    assert seg is not None and seg.ok
    assert (out.effort, out.work) == (seg.effort, seg.work)
    assert seg.effort == pytest.approx(
        trajectory_effort(seg.q, GeometrySettings().trajectory.dt, {})[0]
    )
    # the same timestamp again: the cached segment, with the same figures
    again = advance(initial_state(problem), plan.at(1), problem)
    assert again.segment is seg and again.effort == out.effort


def test_a_segment_solved_in_one_process_is_read_from_disk_in_another(swap_one, tmp_path):
    """Processes share segments through the disk cache: a later one (its in-process cache
    empty) reads the segment instead of solving it, and gets the same joints and effort."""
    from cogmodel.cache import Cache
    from cogmodel.geometry import trajectory

    problem, plan, _ = swap_one
    specs = []

    def recording(spec):
        specs.append(spec)
        return trajectory.solve_segment(spec)

    first = advance(initial_state(problem), plan.at(1), problem, solve=recording)
    store = Cache(tmp_path)
    trajectory.solve_segment.cache_clear()
    solved = trajectory.segment_solver(store)(specs[0])
    assert trajectory.solve_segment.cache_info().misses == 1
    trajectory.solve_segment.cache_clear()  # "another process": nothing solved in memory
    read = trajectory.segment_solver(Cache(tmp_path))(specs[0])
    assert trajectory.solve_segment.cache_info().misses == 0
    assert read is not solved and np.array_equal(read.q, solved.q)
    assert read.effort == solved.effort == first.effort
    # a step through the cached solver ends where the plain one does
    again = advance(
        initial_state(problem), plan.at(1), problem, solve=trajectory.segment_solver(store)
    )
    assert again.state == first.state and again.effort == first.effort


def test_results_do_not_depend_on_the_order_plans_are_solved_in() -> None:
    """The same plan gives the same motion whatever was solved before it (reports are
    byte-for-byte reproducible only if the parallel order of plans does not matter)."""
    from cogmodel.geometry.ik import _cached
    from cogmodel.geometry.trajectory import solve_segment
    from cogmodel.symbolic import solve

    problem = swap_problem()
    plans = solve(problem, "all", max_extra_moves=2).plans[:6]

    def efforts(order) -> dict:
        solve_segment.cache_clear()
        _cached.cache_clear()
        return {plan: round(execute(plan, problem).effort, 9) for plan in order}

    assert efforts(plans) == efforts(tuple(reversed(plans)))


def test_a_parked_stack_keeps_clear_of_its_passengers_target_places():
    from cogmodel.geometry.keyframes import grasp_keyframe, release_keyframe
    from cogmodel.scene import load_problems
    from cogmodel.scene.planar import contact

    problem = load_problems().problem(30)  # R lies on Y: R's target is beside Y's pick-up place
    scene, rob, s = problem.initial, robot(), GeometrySettings()
    seed = np.array(robot().home())[rob.arm_dofs("handL")]
    clearance = s.trajectory.clearance
    grasp = Move("grasp", "Y", "handL", carried=("R",))
    kf = grasp_keyframe("handL", grasp, scene, problem, seed, clearance, 0.0)
    park = Move("place", "Y", "handL", "table", carried=("R",))
    out = release_keyframe("handL", park, kf.grasp, scene, problem, np.array(kf.q), clearance, 0.01)
    for name, pose in out.placed:
        corners = scene.block(name).moved(pose).corners()
        for other in problem.target.blocks:
            if other.name != name:
                assert contact(corners, other.corners()).gap >= 0.01, (name, other.name)


def test_an_idle_hand_lifts_its_load_clear_of_a_block_placed_where_it_was():
    from cogmodel.scene import load_problems

    problem = load_problems().problem(23)  # a tower R, Y, B
    plan = plan_of(problem, [[g("B", "handL"), g("Y", "handR")], [place("B", "R", "handL")]])
    motion = execute(plan, problem)
    assert motion.feasible, motion.reason
    after = motion.configurations[-1]
    b, y = after.block("B"), after.block("Y")
    assert after.block("R").pose.z < b.pose.z < y.pose.z  # B on R where Y was, Y held above it
    assert y.pose.z - b.pose.z >= b.height  # clear of B, not in it
    assert "Y" in motion.held[-1]


def test_an_idle_hand_at_a_block_it_released_gives_way_to_the_other_hand():
    from cogmodel.scene import load_problems

    problem = load_problems().problem(25)
    plan = plan_of(
        problem,
        [
            [g("B", "handL"), g("R", "handR")],
            [fix("R", "table", "handR")],
            [place("B", "table", "handL")],
            [g("B", "handL")],
            [fix("B", "R", "handL")],
        ],
    )
    motion = execute(plan, problem)
    assert motion.feasible, motion.reason
    steps = len(motion.trajectory) - 1
    per = steps // plan.makespan
    right = motion.hands["handR"]
    # handR has no move at t=3, yet its hand leaves the block it fixed at t=2 (B is parked
    # beside it)
    assert np.linalg.norm(right[3 * per, :2] - right[2 * per, :2]) > 0.03


def test_a_stack_parked_beside_a_concurrent_fix_keeps_clear_of_that_hand():
    from cogmodel.geometry.keyframes import hand_blocker
    from cogmodel.scene import load_problems

    problem = load_problems().problem(26)  # B lies across R and Y, both upright
    grasp_yb = Move("grasp", "Y", "handR", carried=("B",))
    park_yb = Move("place", "Y", "handR", "table", carried=("B",))
    plan = plan_of(
        problem,
        [
            [g("R", "handL")],
            [grasp_yb],
            # handR parks Y with B on it while handL lays R down; B must miss handL's wrist
            [park_yb, fix("R", "table", "handL")],
            [g("B", "handL"), g("Y", "handR")],
        ],
    )
    motion = execute(plan, problem)
    assert motion.feasible, motion.reason
    per = (len(motion.trajectory) - 1) // plan.makespan
    left = Pose(*motion.hands["handL"][3 * per])
    parked = motion.configurations[2]
    assert hand_blocker(left, [parked.block("Y"), parked.block("B")], 0.0) is None


def test_a_segment_off_only_by_its_linearised_waypoints_converges_with_one_program():
    """The second-order correction puts the waypoints back on target without another QP."""
    from cogmodel.scene import load_problems

    problem = load_problems().problem(16)  # both hands grasp: B on top, R under Y
    grasp_ry = Move("grasp", "R", "handR", carried=("Y",))
    plan = plan_of(problem, [[g("B", "handL"), grasp_ry]])
    out = advance(initial_state(problem), plan.at(1), problem)
    assert out.feasible, out.reason
    assert out.segment.iterations == 1


def test_programs_solved_through_clarabel_match_cvxpys_own_solve(monkeypatch):
    """``Program.solve`` builds the canonical data itself, hands it reduced to Clarabel and
    reads the joints back: the data are exactly cvxpy's for the program's cvxpy model (every
    entry, row and column, so the same solve), and the joints and optimum those of cvxpy's
    ``Problem.solve`` (problem 17's tower swap, whose first guess violates collision rows)."""
    import cvxpy as cp

    from cogmodel.geometry import qp, trajectory
    from cogmodel.geometry.trajectory import program
    from cogmodel.scene import load_problems

    problem = load_problems().problem(17)
    first = [g("B", "handL"), g("Y", "handR")]
    plan = plan_of(problem, [first, [fix("B", "R", "handL"), fix("Y", "B", "handR")]])
    trajectory.solve_segment.cache_clear()
    checked = []
    solve = program.Program.solve

    def checking(self) -> str:
        status = solve(self)
        model, x = self.model()
        ours, ref = self.data(), qp.problem_data(model, x)
        assert (ours.zero, ours.nonneg, ours.read, ours.offset) == (
            ref.zero,
            ref.nonneg,
            ref.read,
            ref.offset,
        )
        assert np.array_equal(ours.b, ref.b) and np.array_equal(ours.c, ref.c)
        for a, b in ((ours.A, ref.A), (ours.P, ref.P)):
            assert a.shape == b.shape and (a != b).nnz == 0
        mine, theirs = qp.reduce(*_reducible(ours)), qp.reduce(*_reducible(ref))
        for a, b in ((mine.A, theirs.A), (mine.P, theirs.P)):
            assert np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)
            assert np.array_equal(a.data, b.data)
        assert qp.solve_data(ref).objective == self.objective or status != "optimal"
        if status == "optimal" and len(checked) < 2:
            settings = {**qp.CLARABEL_SETTINGS, "input_sparse_dropzeros": True}
            model.solve(solver=cp.CLARABEL, **settings)
            assert model.status == "optimal"
            # Equal within the solver's tolerance: the reduced program's interior-point path
            # differs, and a flat optimum leaves the joints free by up to ~1e-4 rad (well
            # below the SCP's 1 mm); a misread column would be off by tenths of a radian.
            assert np.allclose(x.value.reshape(self.solution.shape), self.solution, atol=1e-3)
            assert math.isclose(model.value, self.objective, rel_tol=1e-5, abs_tol=1e-8)
            checked.append(model.value)
        return status

    monkeypatch.setattr(program.Program, "solve", checking)
    assert execute(plan, problem).feasible
    assert len(checked) == 2


def _reducible(data):
    return data.P, data.c, data.A, data.b, data.zero, data.nonneg


def _first_guess(monkeypatch, problem, plan):
    """The segment of the plan's second timestamp (recorded as it is solved) and its first
    initial guess."""
    from cogmodel.geometry import motion, trajectory
    from cogmodel.geometry.trajectory.contacts import collision_set
    from cogmodel.geometry.trajectory.guesses import initial_guesses

    specs = []

    def recording(spec):
        specs.append(spec)
        return trajectory.solve_segment(spec)

    state = advance(initial_state(problem), plan.at(1), problem).state
    monkeypatch.setattr(motion, "solve_segment", recording)
    advance(state, plan.at(2), problem)
    monkeypatch.undo()
    spec = specs[0]
    return spec, next(initial_guesses(spec, collision_set(spec)[0]))


def _guess_ranges(monkeypatch, problem, plan, names, axis):
    """(low, high) along x (axis 0) or z (axis 1) of the named held blocks at the via step of
    the initial guess of the plan's second timestamp."""
    from cogmodel.geometry.trajectory.arm_path import ArmPath

    spec, guess = _first_guess(monkeypatch, problem, plan)
    via = spec.settings.steps // 2
    out = []
    for am in spec.arms:
        path = ArmPath(am, guess)
        for (block, _), corners in zip(am.held, path.corners, strict=True):
            if block.name in names:
                out.append((corners[via, :, axis].min(), corners[via, :, axis].max()))
    return out


def test_two_hands_swapping_two_blocks_of_a_tower_pass_them_side_by_side(monkeypatch):
    from cogmodel.scene import load_problems

    problem = load_problems().problem(17)  # R, Y, B stacked; B and Y swap places at once
    first = [g("B", "handL"), g("Y", "handR")]
    second = [fix("B", "R", "handL"), fix("Y", "B", "handR")]
    plan = plan_of(problem, [first, second])
    (b_lo, b_hi), (y_lo, y_hi) = _guess_ranges(monkeypatch, problem, plan, ("B", "Y"), axis=0)
    assert b_hi <= y_lo or y_hi <= b_lo  # the guess passes them side by side
    assert execute(plan, problem).feasible


def test_two_hands_swapping_two_blocks_on_the_table_lift_one_over_the_other(monkeypatch):
    from cogmodel.scene import load_problems

    problem = load_problems().problem(6)  # R and Y side by side on the table swap places
    first = [g("R", "handL"), g("Y", "handR")]
    plan = plan_of(problem, [first, [fix("R", "table", "handL"), fix("Y", "table", "handR")]])
    (r_lo, r_hi), (y_lo, y_hi) = _guess_ranges(monkeypatch, problem, plan, ("R", "Y"), axis=1)
    assert r_hi <= y_lo or y_hi <= r_lo  # the guess lifts one over the other
    assert execute(plan, problem).feasible


def test_of_two_loads_one_above_the_other_the_upper_one_passes_over_first(monkeypatch):
    """Problem 1, t=2: R and Y leave the table at once, R to another place on it, Y onto B. The
    planned guess collides, so one load passes over the other: Y, which ends above R, rather
    than R, which needs the smaller rise but would then have to come down past Y."""
    from cogmodel.geometry.trajectory import guesses
    from cogmodel.scene import load_problems

    problem = load_problems().problem(1)
    first = [g("R", "handL"), g("Y", "handR")]
    plan = plan_of(problem, [first, [fix("R", "table", "handL"), place("Y", "B", "handR")]])
    options = []
    passing = guesses._passing_options

    def recording(*args):
        options[:] = passing(*args)
        return options

    monkeypatch.setattr(guesses, "_passing_options", recording)
    spec, _ = _first_guess(monkeypatch, problem, plan)
    assert [am.arm for am in spec.arms] == ["handL", "handR"]
    (_, left), (_, right) = options[0]
    (_, planned_left), (_, planned_right) = options[2]  # over, over, as planned, aside...
    assert right.z > planned_right.z + 0.05 and left == planned_left


def test_a_passing_option_out_of_reach_leaves_no_via_point_as_planned(monkeypatch):
    """Problem 30: R lies on Y and both go to the table at once; the planned guess collides, and
    lifting R over Y puts R's via point out of reach. That option does not keep Y's via point
    as planned (Y rising into R, the collision it is meant to avoid): both arms go straight
    (in joints) from waypoint to waypoint, and the segment is solved with that first guess."""
    from cogmodel.geometry import trajectory
    from cogmodel.scene import load_problems

    problem = load_problems().problem(30)
    first = [g("R", "handL"), g("Y", "handR")]
    plan = plan_of(problem, [first, [fix("R", "table", "handL"), fix("Y", "table", "handR")]])
    spec, guess = _first_guess(monkeypatch, problem, plan)
    T, k = spec.settings.steps, spec.settings.waypoint_steps
    for am in spec.arms:
        dofs = robot().arm_dofs(am.arm)
        halfway = (guess[k, dofs] + guess[T - k, dofs]) / 2
        assert np.allclose(guess[T // 2, dofs], halfway, atol=1e-9), am.arm
    trajectory.solve_segment.cache_clear()
    assert trajectory.solve_segment(spec).ok


def test_a_palm_stays_out_of_the_block_the_other_hand_holds(monkeypatch):
    """Problem 17's tower swap: the guess puts the right palm through B (the elastic program
    prices those rows); the motion found keeps both palms and wrists out of the block the other
    hand carries."""
    from cogmodel.geometry import motion, trajectory
    from cogmodel.geometry.collision import point_clearances
    from cogmodel.geometry.trajectory.arm_path import ArmPath, probe_offsets
    from cogmodel.scene import load_problems

    problem = load_problems().problem(17)
    first = [g("B", "handL"), g("Y", "handR")]
    plan = plan_of(problem, [first, [fix("B", "R", "handL"), fix("Y", "B", "handR")]])
    trajectory.solve_segment.cache_clear()
    segments = []

    def recording(spec):
        segments.append((spec, trajectory.solve_segment(spec)))
        return segments[-1][1]

    monkeypatch.setattr(motion, "solve_segment", recording)
    assert execute(plan, problem).feasible
    spec, seg = next((sp, sg) for sp, sg in segments if all(am.held for am in sp.arms))
    paths = [ArmPath(am, np.array(seg.q)) for am in spec.arms]
    radii = np.array([radius for _, radius in probe_offsets()])
    for a, b in ((0, 1), (1, 0)):
        for t in range(1, spec.settings.steps):
            gaps, _ = point_clearances(
                paths[a].probes[t][:, [0, 2]], radii, paths[b].corners[0][t][None]
            )
            assert gaps.min() > -spec.settings.tolerance, (spec.arms[a].arm, t)


def test_polishing_stops_at_its_own_test_not_at_its_cap_of_programs(monkeypatch):
    """Problem 11's two-hand plan, both hands loaded at t=2: with the programs solved to a 1e-9
    gap (an absolute 1e-9 for an objective of 0.005) the interior-point slack let polishing creep
    in one direction through all 40 of its programs (three of its six polishing runs did, 157
    programs in all). Solved to the gap the stopping test needs, every run ends before the cap
    (3, 6, 5, 14, 7 and 32 programs on the AMD machine: the last a slow descent, not a creep)."""
    from cogmodel.geometry import trajectory
    from cogmodel.geometry.trajectory import program, scp
    from cogmodel.scene import load_problems

    problem = load_problems().problem(11)
    first = [g("B", "handL"), g("Y", "handR")]
    plan = plan_of(problem, [first, [fix("B", "R", "handL"), fix("Y", "B", "handR")]])
    solved, runs = [0], []
    solve, polish = program.Program.solve, scp._polish

    def counting(self) -> str:
        solved[0] += 1
        return solve(self)

    def measured(spec, *args):
        before = solved[0]
        out = polish(spec, *args)
        runs.append((solved[0] - before, spec.settings.polish_iterations))
        return out

    monkeypatch.setattr(program.Program, "solve", counting)
    monkeypatch.setattr(scp, "_polish", measured)
    trajectory.solve_segment.cache_clear()
    assert execute(plan, problem).feasible
    trajectory.solve_segment.cache_clear()
    assert len(runs) >= 2  # the grasps' segment and the loaded one, each at least one guess
    assert all(n < cap for n, cap in runs), runs
    assert sum(n for n, _ in runs) < 100, runs


def test_a_parking_hand_keeps_clear_of_the_block_the_other_hand_fixes_at_once():
    """Problem 16, t=2: the left hand fixes R on the table while the right one parks Y there;
    the parking place is chosen so that the right palm and wrist end clear of R's new place."""
    from cogmodel.geometry.keyframes import hand_blocker
    from cogmodel.scene import load_problems

    problem = load_problems().problem(16)
    first = [g("R", "handL"), g("Y", "handR")]
    plan = plan_of(problem, [first, [fix("R", "table", "handL"), place("Y", "table", "handR")]])
    state = advance(initial_state(problem), plan.at(1), problem).state
    out = advance(state, plan.at(2), problem)
    assert out.feasible, out.reason
    r = out.state.scene.block("R")
    assert r.pose == problem.target.block("R").pose
    assert hand_blocker(out.state.hand("handR"), [r], 0.0) is None


def test_keyframes_that_put_a_palm_inside_the_other_hands_load_are_infeasible():
    """Problem 28: at t=2 the left hand parks B (Y riding on it) where the right hand, holding
    R, has its palm; no trajectory can mend that, so the plan is infeasible, saying why."""
    from cogmodel.scene import load_problems

    problem = load_problems().problem(28)
    riding = ("Y",)
    first = [Move("grasp", "B", "handL", carried=riding), g("R", "handR")]
    rest = [
        [Move("place", "B", "handL", "table", riding)],
        [Move("grasp", "B", "handL", carried=riding)],
    ]
    last = [Move("fix", "B", "handL", "table", riding), fix("R", "Y", "handR")]
    motion_ = execute(plan_of(problem, [first, *rest, last]), problem)
    assert not motion_.feasible
    assert motion_.failed_at == 2
    assert "palm is" in motion_.reason and "inside block Y, held by handL" in motion_.reason


def test_loads_at_one_height_do_not_swap_their_vertical_order():
    """Problem 31 lifts R and Y from the table (same height, their offset only the previous
    segment's numerical noise) into a tower: that is no vertical swap, whatever the noise's
    sign; a tower whose two blocks trade places is one."""
    from cogmodel.geometry.trajectory.guesses import _order_reversed

    for noise in (1e-7, -1e-7):
        assert not _order_reversed(np.array([-0.158, noise]), np.array([-0.002, -0.075]), 1)
    assert _order_reversed(np.array([0.0, 0.1]), np.array([0.004, -0.1]), 1)
    assert not _order_reversed(np.array([0.0, 0.1]), np.array([0.004, -0.1]), 0)


def test_sphere_clearances_broadcast_one_rectangle_per_sphere_or_all_pairs():
    """The paired form (one rectangle per sphere) is the diagonal of the all-pairs form, and a
    sphere inside a rectangle has a negative clearance towards the nearest face."""
    from cogmodel.geometry.collision import point_clearances

    rng = np.random.default_rng(0)
    centres = rng.uniform(-0.1, 0.1, (5, 2))
    poses = zip(rng.uniform(-0.1, 0.1, (5, 2)), rng.uniform(-1.5, 1.5, 5), strict=True)
    rects = np.array([Block("B", "blue", Pose(*c, a)).corners() for c, a in poses])
    radii = np.full(5, 0.01)
    paired, paired_n = point_clearances(centres, radii, rects)
    every, every_n = point_clearances(centres[:, None], radii[:, None], rects[None])
    np.testing.assert_allclose(paired, np.diag(every))
    np.testing.assert_allclose(paired_n, every_n[np.arange(5), np.arange(5)])
    upright = Block("B", "blue", Pose(0.0, 0.0, 0.0)).corners()  # 5 cm wide, 10 cm tall
    inside, normal = point_clearances(np.array([0.015, 0.0]), np.asarray(0.0), upright)
    assert inside == pytest.approx(-0.01) and normal == pytest.approx([1.0, 0.0])


def test_fingertips_stay_above_the_table():
    """Problem 26: at t=5 the left hand, empty, swings from R (just fixed on the table) to Y; its
    joint path took the fingertips 8 mm into the table before they had a table row. No step
    puts them below the table top now."""
    from cogmodel.scene import load_problems

    problem = load_problems().problem(26)
    y_with_b = Move("grasp", "Y", "handR", carried=("B",))
    plan = plan_of(
        problem,
        [
            [g("B", "handL")],
            [place("B", "Y", "handL")],
            [g("R", "handL"), y_with_b],
            [fix("R", "table", "handL"), Move("place", "Y", "handR", "R", carried=("B",))],
            [g("Y", "handL"), g("B", "handR")],
            [fix("Y", "R", "handL"), fix("B", "Y", "handR")],
        ],
    )
    motion = execute(plan, problem)
    assert motion.feasible, motion.reason
    rob = robot()
    tips = [rob.hand_pose(q, arm)[0][2] for q in motion.trajectory for arm in ARMS]
    assert min(tips) > -1e-3


def _rectangle(x: float, z: float, w: float = 0.10, h: float = 0.05) -> np.ndarray:
    """Counter-clockwise corners of an upright w x h rectangle with its lower left at (x, z)."""
    return np.array([[x, z], [x + w, z], [x + w, z + h], [x, z + h]])


def test_a_tie_between_separating_axes_is_broken_the_same_way_under_last_bit_noise():
    """A block as far beyond another's side as above its top: the gaps along x and z are equal
    in exact arithmetic, so which axis wins must not depend on 1e-13 m of noise (it picked
    another collision row, and so another local optimum, under another BLAS kernel)."""
    from cogmodel.geometry.collision import first_max, polygon_clearances

    obstacle = _rectangle(0.0, 0.0)
    found = set()
    for dx, dz in ((0.0, 0.0), (1e-13, -1e-13), (-1e-13, 1e-13), (3e-14, 0.0), (0.0, 3e-14)):
        gap, normal = polygon_clearances(_rectangle(0.12 + dx, 0.07 + dz), obstacle)
        assert math.isclose(gap, 0.02, abs_tol=1e-12)
        found.add(tuple(np.round(normal, 12)))
    assert len(found) == 1, found
    # Beyond the tie, the larger gap wins as before.
    _, normal = polygon_clearances(_rectangle(0.12, 0.07 + 1e-5), obstacle)
    assert np.allclose(normal, [0.0, 1.0])
    assert first_max(np.array([0.3, 0.3 + 1e-15, 0.1])) == 0
    assert first_max(np.array([0.3 - 1e-15, 0.3, 0.1])) == 0
    assert first_max(np.array([0.3, 0.3 + 1e-5, 0.1])) == 1


def test_obstacles_at_the_same_distance_are_ordered_by_index_under_last_bit_noise():
    from cogmodel.geometry.collision import nearest_first

    gaps = np.array([[0.03 + 1e-15, 0.03, 0.01], [0.03, 0.03 + 1e-15, np.inf]])
    assert nearest_first(gaps).tolist() == [[2, 0, 1], [0, 1, 2]]
