"""What a segment's collision rows are about (:class:`CollisionSet`), and what touches what at
its ends: such bodies are exempt from each other's rows near that end, while they part or meet."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogmodel.geometry.collision import TABLE_OBSTACLE, Obstacle, polygon_clearance
from cogmodel.geometry.frames import planar_hand
from cogmodel.geometry.robot import robot
from cogmodel.geometry.trajectory.arm_path import CrossKey, Iterate, held_corners, probe_offsets
from cogmodel.geometry.trajectory.segment import SegmentSpec

#: Bodies (held blocks, obstacles, palms and wrists) closer than this (m) at the start or the end
#: of a segment touch there: they are exempt from each other's rows near that end.
_TOUCH = 2e-3


@dataclass(frozen=True, eq=False)
class CollisionSet:
    """What a segment's collision rows are about, found once per segment from its spec.

    ``obstacles``: the blocks that stay put (neither held nor exempt); ``skips``: per arm and
    held block, (T+1, M + 1) booleans, an obstacle (the last: the table) exempt at step t (see
    :func:`skip_masks`); ``pairs``: the blocks held by the two hands, and ``cross``: each palm
    or wrist against a block the other hand holds, each with whether they touch at the start and
    at the end. One value, because the program's rows, their violations and the initial
    guesses all read these together (and the program's row count follows from them).
    """

    obstacles: list[Obstacle]
    skips: list[list[np.ndarray]]
    pairs: dict[tuple[int, int], tuple[bool, bool]]
    cross: dict[CrossKey, tuple[bool, bool]]


def collision_set(spec: SegmentSpec) -> tuple[CollisionSet, str]:
    """The segment's collision set, with what is wrong if a palm or wrist is inside a block
    the other hand holds at an end (see :func:`cross_windows`), else ""."""
    held_names = {b.name for am in spec.arms for b, _ in am.held}
    obstacles = [
        Obstacle(b.name, b.corners())
        for b in spec.obstacles
        if b.name not in held_names and b.name not in spec.exempt
    ]
    skips = skip_masks(spec, obstacles, contact_windows(spec, [*obstacles, TABLE_OBSTACLE]))
    pairs = pair_windows(spec)
    cross, overlap = cross_windows(spec)
    return CollisionSet(obstacles, skips, pairs, cross), overlap


def contact_windows(spec: SegmentSpec, obstacles: list[Obstacle]):
    """For each arm and held block, the obstacles it touches at the start and at the end."""
    out = []
    for am in spec.arms:
        rob = robot()
        q = np.array(spec.q_start)
        start_hand = planar_hand(*rob.hand_pose(q, am.arm))
        per_block = []
        for c0, c1 in zip(
            held_corners(am, start_hand), held_corners(am, am.goal_hand), strict=True
        ):
            touching0 = {ob.name for ob in obstacles if polygon_clearance(c0, ob)[0] < _TOUCH}
            touching1 = {ob.name for ob in obstacles if polygon_clearance(c1, ob)[0] < _TOUCH}
            per_block.append((touching0, touching1))
        out.append(per_block)
    return out


def pair_windows(spec: SegmentSpec) -> dict[tuple[int, int], tuple[bool, bool]]:
    """Pairs of blocks held by the two moving hands (indices into the flat list of held blocks),
    and whether they touch at the start and at the end (then they are exempt near that end)."""
    if len(spec.arms) != 2:
        return {}
    rob = robot()
    q = np.array(spec.q_start)
    flat0, flat1 = [], []
    for am in spec.arms:
        start = planar_hand(*rob.hand_pose(q, am.arm))
        flat0.append(held_corners(am, start))
        flat1.append(held_corners(am, am.goal_hand))
    n0 = len(spec.arms[0].held)
    out = {}
    for i in range(n0):
        for j in range(len(spec.arms[1].held)):
            t0 = polygon_clearance(flat0[0][i], Obstacle("", flat0[1][j]))[0] < _TOUCH
            t1 = polygon_clearance(flat1[0][i], Obstacle("", flat1[1][j]))[0] < _TOUCH
            out[(i, n0 + j)] = (t0, t1)
    return out


def cross_windows(spec: SegmentSpec) -> tuple[dict[CrossKey, tuple[bool, bool]], str]:
    """Each moving hand's palm and wrist against each block the other moving hand holds, and
    whether they touch at the start and at the end (then exempt near that end, as for pairs);
    with what is wrong if one is inside such a block at an end (keyframes that no trajectory
    can mend), else ""."""
    if len(spec.arms) != 2 or not any(am.held for am in spec.arms):
        return {}, ""
    rob = robot()
    q_goal = np.array(spec.q_start)
    for am in spec.arms:
        q_goal[rob.arm_dofs(am.arm)] = am.goal
    ends = Iterate.kinematics(spec, np.array([spec.q_start, q_goal]))
    out, deepest = {}, (spec.settings.tolerance, "")
    for key in _cross_keys(spec):
        gap = ends.cross_clearance(key)[0]
        out[key] = (bool(gap[0] < _TOUCH), bool(gap[1] < _TOUCH))
        a, i, b, j = key
        for end, depth in (("start", -gap[0]), ("end", -gap[1])):
            if depth > deepest[0]:
                part = "palm" if i == 0 else "wrist"
                what = (
                    f"at the {end}, the {spec.arms[a].arm} {part} is {depth * 1000:.0f} mm inside "
                    f"block {spec.arms[b].held[j][0].name}, held by {spec.arms[b].arm}"
                )
                deepest = (depth, what)
    return out, deepest[1]


def _cross_keys(spec: SegmentSpec) -> list[CrossKey]:
    if len(spec.arms) != 2:
        return []
    return [
        (a, i, 1 - a, j)
        for a in range(2)
        for i in range(len(probe_offsets()))
        for j in range(len(spec.arms[1 - a].held))
    ]


def skip_masks(spec, obstacles, windows) -> list[list[np.ndarray]]:
    """Per arm and held block, (T+1, M + 1) booleans: obstacle (the last: the table) exempt at
    step t because the block touches it at the start (t <= k) or the end (t >= T - k)."""
    T, k = spec.settings.steps, spec.settings.waypoint_steps
    names = [ob.name for ob in obstacles] + ["table"]
    t = np.arange(T + 1)[:, None]
    out = []
    for per_block in windows:
        masks = []
        for touch0, touch1 in per_block:
            in0 = np.array([name in touch0 for name in names])[None]
            in1 = np.array([name in touch1 for name in names])[None]
            masks.append((in0 & (t <= k)) | (in1 & (t >= T - k)))
        out.append(masks)
    return out
