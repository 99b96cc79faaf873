"""Initial guesses of a segment: piecewise-linear joint paths through the waypoints and a via
point above the obstacles, moved so that two loaded hands pass each other."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from cogmodel.geometry.frames import hand_goal, planar_hand, shifted
from cogmodel.geometry.ik import solve_ik
from cogmodel.geometry.robot import robot
from cogmodel.geometry.trajectory.arm_path import Iterate, held_corners, probe_offsets
from cogmodel.geometry.trajectory.constraints import held_depths
from cogmodel.geometry.trajectory.contacts import CollisionSet
from cogmodel.geometry.trajectory.segment import ArmMotion, SegmentSpec
from cogmodel.scene import Pose

#: Largest joint deviation (rad) from halfway between the waypoints that a via point's IK
#: solution may have, per initial guess: a guess on another IK branch would swing the wrist, but
#: in a cramped scene the branch a little farther away may be the one that clears the blocks.
_VIA_DEVIATIONS = (1.2, 1.6)
#: Height (m) of a via point's held blocks (or grasp centre) above the highest obstacle.
_VIA_CLEARANCE = 0.03


def initial_guesses(spec: SegmentSpec, collisions: CollisionSet) -> Iterator[np.ndarray]:
    """Initial guesses, best first: piecewise-linear joint paths through IK solutions of the
    waypoints and a via point above the obstacles. First the via points of the first passing
    option (see ``_passing_options``) with each of ``_VIA_DEVIATIONS``, then the other
    passing options of two loaded hands."""
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    rob = robot()
    tops = [float(ob.corners[:, 1].max()) for ob in collisions.obstacles if ob.corners is not None]
    plans = []  # per arm: (knots, via pose)
    for am in spec.arms:
        start = np.array(am.start)
        goal = np.array(am.goal)
        start_hand = planar_hand(*rob.hand_pose(np.array(spec.q_start), am.arm))
        knots = {0: start, T: goal}
        dep = start_hand
        if am.depart is not None:
            dep = shifted(start_hand, *am.depart)
            res = solve_ik(am.arm, *hand_goal(dep), seed=start, keep_fingers=bool(am.held))
            if res.ok:
                knots[k] = np.array(res.q)
        arr = am.goal_hand
        if am.arrive is not None:
            arr = shifted(arr, *am.arrive)
            res = solve_ik(am.arm, *hand_goal(arr), seed=goal, keep_fingers=bool(am.held))
            if res.ok:
                knots[T - k] = np.array(res.q)
        below = max(
            (-float(c[:, 1].min() - dep.z) for c in held_corners(am, dep)),
            default=0.0,
        )
        z_via = max(dep.z, arr.z, max(tops, default=0.0) + below + _VIA_CLEARANCE)
        plans.append((knots, Pose((dep.x + arr.x) / 2, z_via, (dep.angle + arr.angle) / 2)))

    def collides() -> bool:
        """Whether the via points as planned take a hand into the other hand's load."""
        guess = Iterate.kinematics(spec, _joint_path(spec, plans, _VIA_DEVIATIONS[0]))
        return any(np.any(depth > 0.0) for depth, _ in held_depths(spec, guess, collisions))

    options = _passing_options(spec, plans, collides)
    moved = [
        tuple(a for a, ((_, via), (_, own)) in enumerate(zip(o, plans, strict=True)) if via != own)
        for o in options
    ]
    for deviation in _VIA_DEVIATIONS:
        yield _joint_path(spec, options[0], deviation, moved[0])
    for option, arms in zip(options[1:], moved[1:], strict=True):
        yield _joint_path(spec, option, _VIA_DEVIATIONS[0], arms)


def _joint_path(
    spec: SegmentSpec, plans: list, max_deviation: float, moved: tuple[int, ...] = ()
) -> np.ndarray:
    """The guess through each arm's knots and an IK solution of its via pose. ``moved``: arms
    whose via points a passing option moved; if one of them is out of reach, no arm gets its
    via point (the others' as planned are what a passing option avoids)."""
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    rob = robot()
    Q = np.tile(np.array(spec.q_start), (T + 1, 1))
    vias = []
    for am, (knots, via) in zip(spec.arms, plans, strict=True):
        start, goal = knots[0], knots[T]
        # Seeded halfway between the waypoints' joints (and at them); a solution on another IK
        # branch would make the guess swing its wrist, so the one nearest halfway is kept.
        mid = (knots.get(k, start) + knots.get(T - k, goal)) / 2
        best = None
        for seed in (mid, knots.get(k, start), knots.get(T - k, goal)):
            res = solve_ik(
                am.arm, *hand_goal(via), seed=seed, keep_fingers=bool(am.held), follow=False
            )
            dev = float(np.max(np.abs(np.array(res.q) - mid)))
            if res.ok and dev < max_deviation and (best is None or dev < best[0]):
                best = (dev, np.array(res.q))
        vias.append(None if best is None else best[1])
    if any(vias[a] is None for a in moved):
        vias = [None] * len(vias)
    for am, (knots, _), q_via in zip(spec.arms, plans, vias, strict=True):
        knots = dict(knots)
        if q_via is not None:
            knots[T // 2] = q_via
        dofs = rob.arm_dofs(am.arm)
        ts = sorted(knots)
        for j in range(6):
            Q[:, dofs[j]] = np.interp(np.arange(T + 1), ts, [knots[t][j] for t in ts])
        for j in rob.finger_dofs[am.arm]:
            Q[:, j] = np.linspace(am.fingers[0], am.fingers[1], T + 1)
    return Q


#: Gap (m) between two loaded hands passing each other at the via points of the guess.
_PASSING_GAP = 0.01
#: Least offset (m) of two loads' centres, before and after the move, for their order along an
#: axis to count as swapped: loads side by side at one height (offset ~0, its sign mere
#: numerical noise of the previous segment) do not swap their vertical order.
_SWAP_MARGIN = 0.01


def _body_extent(am: ArmMotion, hand: Pose) -> np.ndarray:
    """(2, 2): the x and z ranges (rows: min, max) of a loaded hand at a planar pose: its held
    blocks' corners and its palm and wrist spheres."""
    approach = np.array([np.sin(hand.angle), -np.cos(hand.angle)])
    centre = np.array([hand.x, hand.z])
    points = [np.concatenate(held_corners(am, hand))]
    for back, radius in probe_offsets():
        probe = centre - approach * back
        points.append(np.array([probe - radius, probe + radius]))
    pts = np.concatenate(points)
    return np.stack([pts.min(axis=0), pts.max(axis=0)])


def _order_reversed(before: np.ndarray, after: np.ndarray, axis: int) -> bool:
    """Whether two loads' order along x (``axis`` 0) or z (1) is reversed by the move: the offset
    of their centres (``before``, ``after``) changes sign, by more than ``_SWAP_MARGIN`` on
    either side."""
    return bool(
        before[axis] * after[axis] < 0 and min(abs(before[axis]), abs(after[axis])) > _SWAP_MARGIN
    )


def _passing_options(spec: SegmentSpec, plans: list, collides: Callable[[], bool]) -> list[list]:
    """Via points of the guesses, in the order tried: as planned, and for two loaded hands
    the ways the hands with their loads (each one body: blocks, palm and wrist) can pass each
    other with ``_PASSING_GAP`` between them at the via points: one body above the other
    (the load above the other at the start, or else at the end, first; then the one that
    needs the smaller rise), or side by side (moved apart by half the overlap each, the
    shorter way first). Loads that swap their vertical order (two blocks of a tower at once;
    a swap is one by more than ``_SWAP_MARGIN``) try side by side first; loads that swap their
    left-right order, one above the other, and so do other loads whose planned guess
    ``collides()`` (takes a hand into the other hand's load); else the via points as planned
    come first."""
    if len(plans) != 2 or not all(am.held for am in spec.arms):
        return [plans]
    rob = robot()
    q = np.array(spec.q_start)
    (am0, am1), (via0, via1) = spec.arms, (plans[0][1], plans[1][1])
    body0, body1 = _body_extent(am0, via0), _body_extent(am1, via1)
    over0 = body1[1, 1] - body0[0, 1] + _PASSING_GAP  # rise of via 0 over body 1
    over1 = body0[1, 1] - body1[0, 1] + _PASSING_GAP
    right = body1[1, 0] - body0[0, 0] + _PASSING_GAP  # shift of body 0 right of body 1
    left = body0[1, 0] - body1[0, 0] + _PASSING_GAP
    aside = sorted(
        [
            (right, (shifted(via0, right / 2, 0.0), shifted(via1, -right / 2, 0.0))),
            (left, (shifted(via0, -left / 2, 0.0), shifted(via1, left / 2, 0.0))),
        ],
        key=lambda o: o[0],
    )

    def centre(am: ArmMotion, hand: Pose) -> np.ndarray:
        return np.concatenate(held_corners(am, hand)).mean(axis=0)

    start0, start1 = (planar_hand(*rob.hand_pose(q, am.arm)) for am in spec.arms)
    before = centre(am0, start0) - centre(am1, start1)
    after = centre(am0, am0.goal_hand) - centre(am1, am1.goal_hand)
    # Load 0 above load 1 (+1), below (-1), or neither, by more than _SWAP_MARGIN: at the start,
    # else at the end. The load already above goes over first (the other would have to climb
    # past it and come back); then the smaller rise.
    above = next((float(np.sign(d[1])) for d in (before, after) if abs(d[1]) > _SWAP_MARGIN), 0.0)
    over = sorted(
        [
            ((above < 0, over0), (shifted(via0, 0.0, over0), via1)),
            ((above > 0, over1), (via0, shifted(via1, 0.0, over1))),
        ],
        key=lambda o: o[0],
    )
    planned = [(0.0, (via0, via1))]
    if _order_reversed(before, after, axis=1):
        order = aside + planned + over
    elif _order_reversed(before, after, axis=0) or collides():
        order = over + planned + aside
    else:
        order = planned + over + aside
    knots = (plans[0][0], plans[1][0])
    return [[(knots[0], v0), (knots[1], v1)] for _, (v0, v1) in order]
