"""From plan to motion: keyframes and trajectories timestamp by timestamp, and their effort.

The incremental API is what the model layer needs to interleave physics: :func:`advance` runs one
timestamp from a :class:`MotionState` (robot joints, the scene, what each hand holds) and
returns the next state, or the reason the timestamp cannot be executed; :func:`with_scene`
replaces the block poses (after a fall); :func:`execute` folds :func:`advance` over a plan.

Infeasibility (no keyframe, an infeasible or unconverged trajectory program, a move the state
does not allow) is always a result with a recorded reason, never an exception and never a
silent success.

Units: lengths m, angles rad, time s (``settings.trajectory.duration`` per timestamp), effort
J s (kinetic energy integrated over time), work J (see :mod:`cogmodel.geometry.effort`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from cogmodel.geometry.collision import TIE
from cogmodel.geometry.frames import hand_goal, planar_hand, shifted
from cogmodel.geometry.ik import solve_ik
from cogmodel.geometry.keyframes import (
    Grasp,
    Keyframe,
    KeyframeError,
    grasp_keyframe,
    probes,
    release_keyframe,
)
from cogmodel.geometry.robot import ARMS, FINGER_OPEN, robot
from cogmodel.geometry.steadying import let_go_keyframe, steady_keyframe
from cogmodel.geometry.trajectory import (
    ArmMotion,
    Segment,
    SegmentSpec,
    TrajectorySettings,
    solve_segment,
)
from cogmodel.scene import TABLE, Block, Pose, Problem, Relations, Scene, relations
from cogmodel.scene.planar import contact
from cogmodel.symbolic.plan import Move, Plan


@dataclass(frozen=True)
class GeometrySettings:
    """Settings of the geometric solver (lengths in m)."""

    trajectory: TrajectorySettings = field(default_factory=TrajectorySettings)
    #: Free space kept around a block placed on the table.
    place_gap: float = 0.01
    #: Lift off / set down height of a held block, and retreat / approach distance of a hand.
    lift: float = 0.03
    approach: float = 0.04


@dataclass(frozen=True)
class MotionState:
    """Robot joints (16), the scene (held blocks at the hand), and what each hand holds.

    ``at_block`` lists the hands that have just released a block and will retreat from it;
    ``steadies`` the hands that hold a block still where it is (hand, block), beyond the paper.
    """

    q: tuple[float, ...]
    scene: Scene
    grasps: tuple[tuple[str, Grasp], ...] = ()
    at_block: tuple[str, ...] = ()
    steadies: tuple[tuple[str, str], ...] = ()

    def grasp(self, hand: str) -> Grasp | None:
        return dict(self.grasps).get(hand)

    def steadied(self, hand: str) -> str | None:
        """The block ``hand`` holds still, or None."""
        return dict(self.steadies).get(hand)

    @property
    def held(self) -> frozenset[str]:
        """The blocks a hand carries or holds still: fixed to it in the physics check."""
        return frozenset(n for _, g in self.grasps for n in g.names) | {b for _, b in self.steadies}

    def hand(self, arm: str) -> Pose:
        """The planar pose of a hand."""
        return planar_hand(*robot().hand_pose(np.array(self.q), arm))


@dataclass(frozen=True, eq=False)
class StepOutcome:
    """One timestamp: the next state and its segment, or the reason it cannot be executed."""

    feasible: bool
    reason: str
    state: MotionState
    segment: Segment | None = None
    effort: float = 0.0
    work: float = 0.0


def initial_state(problem: Problem) -> MotionState:
    """The robot at home, hands empty and open, the blocks of the initial scene."""
    return MotionState(tuple(float(v) for v in robot().home()), problem.initial)


def with_scene(state: MotionState, scene: Scene) -> MotionState:
    """The state with the blocks at their poses in ``scene`` (e.g. settled after a fall).

    Held blocks stay where the hands hold them (physics keeps them fixed to the hand).
    """
    poses = {b.name: b.pose for b in scene.blocks if b.name not in state.held}
    return replace(state, scene=state.scene.with_poses(poses))


def lifted(
    state: MotionState, moves: tuple[Move, ...], settings: GeometrySettings | None = None
) -> MotionState | None:
    """The state a moment into the timestamp's ``moves``: the loads that a Place or Fix carries
    raised straight up by ``settings.lift`` (the depart waypoint of :func:`_arm_motions`, where
    a load has just left its support), every other block where it is, the hands' joints as at
    the start (the physics check reads only the scene and the held blocks). None if no move
    carries a load off (loads an idle hand lifts out of the way are not included: whether it
    gives way is only decided with the segment)."""
    settings = settings or GeometrySettings()
    load = [
        n
        for m in moves
        if m.kind in ("place", "fix") and (g := state.grasp(m.hand))
        for n in g.names
    ]
    if not load:
        return None
    scene = state.scene
    up = {n: shifted(scene.block(n).pose, 0.0, settings.lift) for n in load}
    return replace(state, scene=scene.with_poses(up))


def _check(state: MotionState, moves: tuple[Move, ...]) -> str | None:
    hands = [m.hand for m in moves]
    if len(set(hands)) != len(hands):
        return "one hand has two moves at the same time"
    for m in moves:
        if m.hand not in ARMS:
            return f"unknown hand {m.hand!r}"
        if m.obj not in state.scene.names:
            return f"{m} names an unknown block"
        g = state.grasp(m.hand)
        steadied = state.steadied(m.hand)
        if m.kind == "release":
            if steadied != m.obj:
                return f"{m}: {m.hand} does not steady {m.obj}"
        elif steadied is not None:
            return f"{m}: {m.hand} steadies {steadied}"
        elif m.kind in ("grasp", "steady"):
            if g is not None:
                return f"{m}: {m.hand} already holds {g.obj}"
            if m.obj in state.held:
                return f"{m}: {m.obj} is held by the other hand"
        elif g is None or g.obj != m.obj:
            return f"{m}: {m.hand} does not hold {m.obj}"
    return None


def _offset(hand: Pose, distance: float) -> tuple[float, float]:
    """x-z offset ``distance`` back along the hand's approach axis (towards the palm)."""
    return (-distance * math.sin(hand.angle), distance * math.cos(hand.angle))


#: An idle palm nearer than the separation plus this to a moving hand's keyframe or waypoint
#: palms gives way: the moving hand's path bends around it only within that margin.
_GIVE_WAY_MARGIN = 0.03


def _give_way(
    state: MotionState,
    arm: str,
    moving_palms: list[np.ndarray],
    placed: list[Block],
    settings: GeometrySettings,
) -> ArmMotion | None:
    """The motion of an idle arm that is in the moving hands' way, as a person moves it: an
    empty hand whose palm comes near the moving palms (at their keyframes and waypoints) moves
    away (backing off first if still at the block it released); a loaded hand whose load
    overlaps where a block is released (or whose palm is in the way) lifts the load clear.
    None if the arm is not in the way (it stays put) or cannot reach the pose."""
    hand = state.hand(arm)
    room = settings.trajectory.separation + _GIVE_WAY_MARGIN

    def distance(pose: Pose) -> float:
        palm = probes(pose)[0][0]
        return min((float(np.linalg.norm(palm - p)) for p in moving_palms), default=np.inf)

    near = distance(hand) < room
    grasp = state.grasp(arm)
    held: tuple = ()
    if grasp is not None:
        load = [state.scene.block(n) for n in grasp.names]
        rise = _rise_over(load, placed, settings)
        if rise is None and not near:
            return None
        goal = shifted(hand, 0.0, settings.lift if rise is None else rise)
        held = tuple((b, r) for b, (_, r) in zip(load, grasp.held, strict=True))
        depart: tuple[float, float] | None = (0.0, settings.lift)
        width = state.scene.block(grasp.obj).depth / 2
        fingers = (width, width)
    elif near:
        # Backed off along the approach axis (if still at a block), straight up, or towards
        # the arm's resting side; the first that leaves room, else the one that leaves most.
        depart = _offset(hand, settings.approach) if arm in state.at_block else None
        back = depart or (0.0, 0.0)
        home = planar_hand(*robot().hand_pose(robot().home(), arm))
        side = math.copysign(settings.approach, home.x - hand.x)
        up = settings.approach + settings.lift
        goals = [
            shifted(hand, back[0], back[1] + settings.lift),
            shifted(hand, 0.0, up),
            shifted(hand, side, up),
        ]
        goal = next((g for g in goals if distance(g) >= room), max(goals, key=distance))
        if distance(goal) <= distance(hand):
            return None
        fingers = (FINGER_OPEN, FINGER_OPEN)
    else:
        return None
    dofs = robot().arm_dofs(arm)
    res = solve_ik(arm, *hand_goal(goal), seed=np.array(state.q)[dofs], keep_fingers=bool(held))
    if not res.ok:
        return None
    start = tuple(float(v) for v in np.array(state.q)[dofs])
    return ArmMotion(arm, start, res.q, goal, held, depart, None, fingers)


def _rise_over(load: list[Block], placed: list[Block], settings: GeometrySettings) -> float | None:
    """How far a held load must rise to clear released blocks it overlaps (at their final
    poses or a set-down height above): over their tops by the lift and the place gap."""
    lifted = [b.moved(shifted(b.pose, 0.0, settings.lift)) for b in placed]
    hit = [
        p
        for p, up in zip(placed, lifted, strict=True)
        if any(
            contact(b.corners(), o.corners()).gap < settings.place_gap - TIE
            for b in load
            for o in (p, up)
        )
    ]
    if not hit:
        return None
    top = max(float(c[:, 1].max()) for p in hit for c in [p.corners()])
    bottom = min(float(c[:, 1].min()) for b in load for c in [b.corners()])
    return top - bottom + settings.lift + settings.place_gap


def advance(
    state: MotionState,
    moves: tuple[Move, ...],
    problem: Problem,
    settings: GeometrySettings | None = None,
    solve: Callable[[SegmentSpec], Segment] | None = None,
) -> StepOutcome:
    """Keyframes and the trajectory of one timestamp's moves (different hands, simultaneous).

    ``solve`` solves the trajectory segment: :func:`solve_segment` (None), or the same through
    a disk cache (:func:`~cogmodel.geometry.trajectory.segment_solver`)."""
    settings = settings or GeometrySettings()
    bad = _check(state, moves)
    if bad is not None:
        return StepOutcome(False, bad, state)
    try:
        keyframes = _keyframes(state, moves, problem, settings)
    except KeyframeError as exc:
        return StepOutcome(False, str(exc), state)
    arms, exempt = _arm_motions(state, moves, keyframes, settings)
    moving_held = {n for am in arms for b, _ in am.held for n in [b.name]}
    spec = SegmentSpec(
        tuple(arms),
        state.q,
        tuple(b for b in state.scene.blocks if b.name not in moving_held),
        tuple(sorted(exempt)),
        settings.trajectory,
    )
    seg = (solve or solve_segment)(spec)
    if not seg.ok:
        return StepOutcome(False, seg.reason, state, seg)
    new_state = _next_state(state, moves, keyframes, arms, seg)
    return StepOutcome(True, "", new_state, seg, seg.effort, seg.work)


#: The moves that take hold of a block (a grasp or a steady): chosen after a concurrent release.
_TAKING = ("grasp", "steady")


def _keyframes(
    state: MotionState, moves: tuple[Move, ...], problem: Problem, settings: GeometrySettings
) -> dict[str, Keyframe]:
    """The keyframe of each move, chosen one after the other so that each keeps clear of those
    chosen before (raises :class:`KeyframeError` for a move that has none)."""
    rob = robot()
    q = np.array(state.q)
    scene = state.scene
    keyframes: dict[str, Keyframe] = {}
    palms: dict[str, np.ndarray] = {a: probes(state.hand(a))[0][0] for a in ARMS}
    # A grasp is chosen after a concurrent release, with the released block at its new place
    # (where it is when the grasp is made), so that the grasping hand keeps out of it; a
    # parking place after a concurrent Fix (whose pose is given), so that it can leave room
    # for that hand.
    fixing = any(m.kind == "fix" for m in moves)
    parking = {m.hand for m in moves if fixing and m.kind == "place" and m.support == TABLE}
    for m in sorted(moves, key=lambda m: (m.hand in parking, m.kind in _TAKING, m.hand)):
        seed = q[rob.arm_dofs(m.hand)]
        avoid = tuple(p for a, p in palms.items() if a != m.hand)
        if m.kind == "release":
            hand = state.hand(m.hand)
            kf = let_go_keyframe(m.hand, m, shifted(hand, *_offset(hand, settings.approach)), seed)
        elif m.kind in ("grasp", "steady"):  # a steady is a pinch that does not lift
            pinch = steady_keyframe if m.kind == "steady" else grasp_keyframe
            kf = pinch(
                m.hand,
                m,
                scene,
                problem,
                seed,
                settings.trajectory.clearance,
                settings.trajectory.separation,
                avoid,
            )
        else:
            kf = _release(state, m, moves, scene, problem, seed, settings, keyframes)
            scene = scene.with_poses(dict(kf.placed))
        keyframes[m.hand] = kf
        palms[m.hand] = probes(kf.hand)[0][0]
    return keyframes


def _release(
    state: MotionState,
    m: Move,
    moves: tuple[Move, ...],
    scene: Scene,
    problem: Problem,
    seed: np.ndarray,
    settings: GeometrySettings,
    keyframes: dict[str, Keyframe],
) -> Keyframe:
    """The keyframe of a Place or Fix among the blocks the other hand moves at the same time
    (``keyframes``: those chosen so far); if an idle hand's load is in the way, among the
    places it would leave when lifted clear (see :func:`_give_way`)."""
    grasp = state.grasp(m.hand)
    assert grasp is not None
    in_flight = frozenset(
        n
        for other in moves
        if other.hand != m.hand and other.kind != "grasp"
        for n in state.grasp(other.hand).names
    )
    clearance = settings.trajectory.clearance
    args = (m.hand, m, grasp, scene, problem, seed, clearance, settings.place_gap)
    done = tuple(keyframes.values())
    try:
        return release_keyframe(*args, in_flight, done)
    except KeyframeError:
        # An idle hand's load in the way is lifted clear of the release (by _give_way).
        idle_load = frozenset(
            n for a, g in state.grasps if a not in {x.hand for x in moves} for n in g.names
        )
        if not idle_load:
            raise
        return release_keyframe(*args, in_flight | idle_load, done)


def _disturbed(rel: Relations, grasp: Grasp) -> set[str]:
    """Blocks resting on a held block but not held: the move disturbs them (exempt from the
    segment's collision rows)."""
    return {b for n in grasp.names for b in rel.supported_by(n)} - set(grasp.names)


def _arm_motions(
    state: MotionState,
    moves: tuple[Move, ...],
    keyframes: dict[str, Keyframe],
    settings: GeometrySettings,
) -> tuple[list[ArmMotion], set[str]]:
    """The segment's arm motions, by arm: each moving hand from its start to its keyframe, with
    its waypoints (depart from a held load's support or a released block, arrive at the
    keyframe), and the idle arms that give way; with the blocks their loads disturb."""
    rob = robot()
    q = np.array(state.q)
    arms = []
    exempt: set[str] = set()
    rel = relations(state.scene)
    moving_palms: list[np.ndarray] = []
    for m in sorted(moves, key=lambda m: m.hand):
        kf = keyframes[m.hand]
        start_hand = state.hand(m.hand)
        grasp = state.grasp(m.hand)
        if grasp is not None:
            held = tuple((state.scene.block(n), r) for n, r in grasp.held)
            depart: tuple[float, float] | None = (0.0, settings.lift)
            exempt |= _disturbed(rel, grasp)
        else:
            held = ()
            depart = _offset(start_hand, settings.approach) if m.hand in state.at_block else None
        if m.kind in _TAKING:
            arrive = _offset(kf.hand, settings.approach)
            fingers = (FINGER_OPEN, state.scene.block(m.obj).depth / 2)
        elif m.kind == "release":  # backs off along the approach axis: no waypoint
            arrive = None
            fingers = (state.scene.block(m.obj).depth / 2, FINGER_OPEN)
        else:
            arrive = (0.0, settings.lift)
            fingers = (state.scene.block(m.obj).depth / 2, FINGER_OPEN)
        arms.append(
            ArmMotion(
                m.hand,
                tuple(float(v) for v in q[rob.arm_dofs(m.hand)]),
                kf.q,
                kf.hand,
                held,
                depart,
                arrive,
                fingers,
            )
        )
        moving_palms.append(probes(kf.hand)[0][0])
        for base, off in ((start_hand, depart), (kf.hand, arrive)):
            if off is not None:
                moving_palms.append(probes(shifted(base, *off))[0][0])
    placed = [state.scene.block(n).moved(p) for kf in keyframes.values() for n, p in kf.placed]
    for arm in ARMS:
        if arm in keyframes or state.steadied(arm) is not None:
            continue  # a steadying hand keeps its block still: it does not give way
        way = _give_way(state, arm, moving_palms, placed, settings)
        if way is not None:
            arms.append(way)
            g = state.grasp(arm)
            if g is not None:
                exempt |= _disturbed(rel, g)
    arms.sort(key=lambda am: am.arm)
    return arms, exempt


def _next_state(
    state: MotionState,
    moves: tuple[Move, ...],
    keyframes: dict[str, Keyframe],
    arms: list[ArmMotion],
    seg: Segment,
) -> MotionState:
    """The state at the end of a feasible segment: the joints at its end, the released blocks
    at their places (and loads lifted out of the way at theirs), the grasps made, and the hands
    that released a block marked as at it."""
    grasps = dict(state.grasps)
    steadies = dict(state.steadies)
    moved = {am.arm for am in arms}
    at_block = [a for a in state.at_block if a not in moved]
    final_poses = {}
    for am in arms:
        g = grasps.get(am.arm)
        if am.arm not in keyframes and g is not None:  # a load lifted out of the way
            final_poses.update(g.poses(am.goal_hand))
    for m in moves:
        kf = keyframes[m.hand]
        if m.kind == "steady":
            steadies[m.hand] = m.obj
        elif m.kind == "release":
            steadies.pop(m.hand)
        elif m.kind == "grasp":
            assert kf.grasp is not None
            grasps[m.hand] = kf.grasp
        else:
            grasps.pop(m.hand)
            final_poses.update(dict(kf.placed))
            at_block.append(m.hand)
    return MotionState(
        tuple(float(v) for v in seg.q[-1]),
        state.scene.with_poses(final_poses),
        tuple(sorted(grasps.items())),
        tuple(sorted(at_block)),
        tuple(sorted(steadies.items())),
    )


@dataclass(frozen=True, eq=False)
class Motion:
    """A plan's motion. Arrays run over trajectory time steps (all segments concatenated).

    ``configurations[i]`` / ``held[i]``: the scene and the held blocks at the end of timestamp
    i + 1 (up to the last executed one). ``failed_at``: the timestamp that could not be executed.
    ``hands[arm]``: planar hand poses (x, z, phi) per step; ``blocks[name]``: block poses.
    """

    plan: Plan
    feasible: bool
    reason: str
    effort: float
    work: float
    steps: int
    configurations: tuple[Scene, ...]
    held: tuple[frozenset[str], ...]
    trajectory: np.ndarray
    hands: dict[str, np.ndarray]
    blocks: dict[str, np.ndarray]
    failed_at: int | None = None
    solve_seconds: float = 0.0


def execute(
    plan: Plan,
    problem: Problem,
    settings: GeometrySettings | None = None,
    after: Callable[[int, MotionState], MotionState] | None = None,
    solve: Callable[[SegmentSpec], Segment] | None = None,
) -> Motion:
    """Run :func:`advance` over every timestamp of the plan (stops at the first infeasible one).

    ``after(t, state)`` may replace the state reached at timestamp ``t`` (the model's physics
    lets a configuration that fell settle there), and the plan goes on from what it returns.
    ``solve``: as for :func:`advance`.
    """
    state = initial_state(problem)
    names = problem.initial.names
    qs = [np.array(state.q)[None]]
    hands = {a: [np.array([[*_pose(state.hand(a))]])] for a in ARMS}
    blocks = {n: [np.array([[*_pose(state.scene.block(n).pose)]])] for n in names}
    configurations, held = [], []
    effort = work = seconds = 0.0
    reason, failed = "", None
    for t in range(1, plan.makespan + 1):
        out = advance(state, plan.at(t), problem, settings, solve)
        if out.segment is not None:
            seconds += out.segment.solve_seconds
        if not out.feasible:
            reason, failed = f"t={t}: {out.reason}", t
            break
        seg = out.segment
        assert seg is not None
        qs.append(seg.q[1:])
        for a in ARMS:
            hands[a].append(seg.hands[a][1:])
        steps = len(seg.q) - 1
        for n in names:
            if n in seg.blocks:
                blocks[n].append(seg.blocks[n][1:])
            else:
                pose = _pose(out.state.scene.block(n).pose)
                blocks[n].append(np.tile(pose, (steps, 1)))
        effort += out.effort
        work += out.work
        state = out.state if after is None else after(t, out.state)
        configurations.append(state.scene)
        held.append(state.held)
    traj = np.concatenate(qs)
    return Motion(
        plan,
        failed is None,
        reason,
        effort,
        work,
        len(traj) - 1,
        tuple(configurations),
        tuple(held),
        traj,
        {a: np.concatenate(v) for a, v in hands.items()},
        {n: np.concatenate(v) for n, v in blocks.items()},
        failed,
        seconds,
    )


def _pose(p: Pose) -> tuple[float, float, float]:
    return (p.x, p.z, p.angle)
