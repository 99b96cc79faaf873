"""Keyframes of a steadying hand (beyond the paper): Steady(obj) and Release(obj).

A steadying hand holds a block still where it is while the other hand works. This robot's hand
touches a block with its fingers, closed on the block's front and back faces (the palm sphere
sits a finger's length up the approach axis, as in a grasp), so the contact pose is a pinch at
the block's current pose that does not lift it: the grasp centre on the block's long axis (at
its centre or up to 4 cm to either side), the hand at a tilt from vertical. Of those, the most
upright and centred pinch whose palm and wrist keep clear of every block, at the blocks'
current poses and at their target poses (where the other hand is about to put them), that
keeps ``separation`` from the other hand's palm and that inverse kinematics reaches.
Release(obj) opens the fingers and backs the hand off along its approach axis.
"""

from __future__ import annotations

import numpy as np

from cogmodel.geometry.frames import local_point
from cogmodel.geometry.keyframes import (
    _FINE_GRID,
    MAX_TILT,
    Keyframe,
    KeyframeError,
    _ik,
    hand_blocker,
    probes,
)
from cogmodel.scene import Pose, Problem, Scene
from cogmodel.symbolic.plan import Move


def steady_keyframe(
    arm: str,
    move: Move,
    scene: Scene,
    problem: Problem,
    seed: np.ndarray,
    clearance: float,
    separation: float,
    avoid: tuple[np.ndarray, ...] = (),
) -> Keyframe:
    """The keyframe of Steady(obj) in ``scene``: a pinch at the block's pose (see the module
    notes); ``avoid``: palm positions (x-z) of the other hand."""
    obj = scene.block(move.obj)
    offsets, tilts = _FINE_GRID
    candidates = sorted(
        (abs(phi) + 2 * abs(s), s, phi) for s in offsets for phi in tilts if abs(phi) <= MAX_TILT
    )
    keep_out = [*scene.blocks, *(b for b in problem.target.blocks if b.name != move.obj)]
    reason = f"no pinch of {move.obj} within the hand's tilt range"
    for _, s, phi in candidates:
        cx, cz = local_point(obj.pose, 0.0, s)
        hand = Pose(float(cx), float(cz), phi)
        blocker = hand_blocker(hand, keep_out, clearance)
        if blocker is not None:
            reason = f"the hand cannot steady {move.obj}: its palm or wrist hits {blocker}"
            continue
        if any(np.linalg.norm(probes(hand)[0][0] - p) < separation for p in avoid):
            reason = f"the hand cannot steady {move.obj}: the other hand is in the way"
            continue
        q = _ik(arm, hand, seed)
        if q is None:
            reason = f"inverse kinematics finds no {arm} pose to steady {move.obj}"
            continue
        return Keyframe(hand, q, None)
    raise KeyframeError(reason)


def let_go_keyframe(arm: str, move: Move, back: Pose, seed: np.ndarray) -> Keyframe:
    """The keyframe of Release(obj): the open hand at ``back``, backed off from the block."""
    q = _ik(arm, back, seed)
    if q is None:
        raise KeyframeError(f"inverse kinematics finds no {arm} pose to let go of {move.obj}")
    return Keyframe(back, q, None)
