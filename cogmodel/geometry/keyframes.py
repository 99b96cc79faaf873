"""Keyframes: where the hand must be at the end of a move, and how it holds what it carries.

* Grasp(obj): the grasp centre on the block's long axis (at its centre or up to 4 cm to either
  side), the hand tilted by ``phi``. A front/back pinch holds at any tilt, so the tilt is chosen:
  the most upright one that splits the rotation the block needs until its Fix, keeps the palm and
  wrist clear of every block now and at the Fix (among the other blocks' target poses and, where
  possible, their current ones), and that inverse kinematics reaches (at the Fix too).
* Place(obj, table): the free table place nearest to where the block was picked up (the proxy for
  least effort: the hand travels least), in the stable orientation nearest to the block's current
  one, at least ``place_gap`` away from every other block and within the table's usable stretch.
* Place(obj, X): centred on X's upper face, turned to X's orientation (modulo quarter turns).
* Fix(obj, support): the block's pose in the target scene.
Blocks in ``carried`` ride along at their poses relative to the hand, fixed at the grasp.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from cogmodel.geometry.collision import TIE, nearest_first, point_clearances
from cogmodel.geometry.frames import compose, hand_goal, local_point, relative, wrap
from cogmodel.geometry.ik import solve_ik
from cogmodel.geometry.robot import robot
from cogmodel.scene import TABLE, Block, Pose, Problem, Scene
from cogmodel.scene.planar import contact
from cogmodel.symbolic.plan import Move

#: Largest hand tilt from vertical (rad): beyond it the forearm would sweep the table.
MAX_TILT = 1.35
#: Grasp grid: offsets of the grasp centre along the block's long axis (m) and tilt steps (rad)
#: from the split tilt. The coarse grid is tried first, so that a grasp it finds stays as it
#: was; the fine one (in between and beyond) only where the coarse one has no legal grasp.
_COARSE_GRID = ((0.0, 0.03, -0.03), (0.0, 0.5, -0.5, 1.0, -1.0))
_FINE_GRID = (
    (0.0, 0.015, -0.015, 0.03, -0.03, 0.04, -0.04),
    tuple(k * 0.25 * sign for k in range(6) for sign in ((1,) if k == 0 else (1, -1))),
)
#: Spacing (m) of the table places a Place(obj, table) tries.
_PLACE_STEP = 0.005


@dataclass(frozen=True)
class Grasp:
    """What a hand holds: ``obj`` and the blocks riding on it, as poses in the hand frame."""

    obj: str
    held: tuple[tuple[str, Pose], ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.held)

    def poses(self, hand: Pose) -> dict[str, Pose]:
        """World poses of the held blocks for a hand pose."""
        return {n: compose(hand, rel) for n, rel in self.held}

    def hand_for(self, obj_pose: Pose) -> Pose:
        """The hand pose that puts ``obj`` at ``obj_pose``."""
        rel = dict(self.held)[self.obj]
        inv = relative(rel, Pose(0.0, 0.0, 0.0))
        return compose(obj_pose, inv)


@dataclass(frozen=True)
class Keyframe:
    """The end of one hand's move: hand pose, arm joints, and the blocks it leaves or takes."""

    hand: Pose
    q: tuple[float, ...]
    grasp: Grasp | None  # what the hand holds after the move (None after a release)
    placed: tuple[tuple[str, Pose], ...] = ()  # blocks released, at their final poses


class KeyframeError(Exception):
    """A move has no reachable, collision-free keyframe; the message is the recorded reason."""


def probes(hand: Pose) -> tuple[tuple[np.ndarray, float], ...]:
    """Palm and wrist spheres (centre in x-z, radius) of a hand pose."""
    spec = robot().spec
    f, h = spec.finger[0], spec.hand[0]
    return (
        (local_point(hand, 0.0, f), spec.palm_radius),
        (local_point(hand, 0.0, f + h), spec.wrist_radius),
    )


def hand_blocker(hand: Pose, blocks: Iterable[Block], clearance: float) -> str | None:
    """The first block (or ``table``) that the hand's palm or wrist comes closer to than allowed."""
    blocks = list(blocks)
    rects = np.array([b.corners() for b in blocks]).reshape(-1, 4, 2)
    for centre, radius in probes(hand):
        if centre[1] - radius < clearance:
            return TABLE
        gaps = point_clearances(centre, np.asarray(radius), rects)[0]
        hits = np.flatnonzero(gaps < clearance)
        if len(hits):
            return blocks[hits[0]].name
    return None


def _ik(arm: str, hand: Pose, seed: np.ndarray, loaded: bool = False) -> tuple[float, ...] | None:
    res = solve_ik(arm, *hand_goal(hand), seed=seed, keep_fingers=loaded)
    return res.q if res.ok else None


def stable_angles(angle: float) -> tuple[float, ...]:
    """Upright and lying angles, each as the representative nearest to ``angle``."""
    out = []
    for base in (0.0, math.pi / 2):
        k = round((angle - base) / math.pi)
        out.append(base + k * math.pi)
    return tuple(sorted(out, key=lambda a: abs(a - angle)))


def up_axis(block: Block) -> tuple[np.ndarray, float]:
    """The block's local axis pointing most upward (world x-z unit vector) and its half extent."""
    r = block.pose.rotation()
    axes = [(r[:, 0], block.width / 2), (r[:, 1], block.height / 2)]
    axes += [(-a, e) for a, e in axes]
    return max(axes, key=lambda ae: ae[0][1])


def _extent(block: Block, angle: float, direction: np.ndarray) -> float:
    """Half extent of the block turned to ``angle`` along a world direction."""
    r = Pose(0.0, 0.0, angle).rotation()
    local = np.abs(r.T @ direction)
    return float(local[0] * block.width / 2 + local[1] * block.height / 2)


def on_top_pose(obj: Block, support: Block) -> Pose:
    """``obj`` centred on ``support``'s upper face, turned to the support's orientation."""
    up, half = up_axis(support)
    base = support.pose.angle
    k = round((obj.pose.angle - base) / (math.pi / 2))
    angle = base + k * math.pi / 2
    centre = np.array([support.pose.x, support.pose.z]) + up * (half + _extent(obj, angle, up))
    return Pose(float(centre[0]), float(centre[1]), angle)


def _overlap(blocks: dict[str, Pose], scene: Scene, ignore: set[str], gap: float) -> str | None:
    """The first block of the scene (not in ``ignore``) that a placed block comes within ``gap``."""
    for name, pose in blocks.items():
        corners = scene.block(name).moved(pose).corners() if name in scene.names else None
        if corners is None:
            continue
        for other in scene.blocks:
            if other.name in ignore:
                continue
            if contact(corners, other.corners()).gap < gap - TIE:
                return other.name
    return None


def grasp_keyframe(
    arm: str,
    move: Move,
    scene: Scene,
    problem: Problem,
    seed: np.ndarray,
    clearance: float,
    separation: float,
    avoid: tuple[np.ndarray, ...] = (),
) -> Keyframe:
    """The keyframe of Grasp(obj) in ``scene``.

    The grasp anticipates the block's final placement (its pose in the target scene): the tilt
    splits the rotation still to come, and the Fix must be reachable and collision-free -- among
    the other blocks' target poses and, if possible, also their current ones (a block that is
    not in the way of the Fix may still stand where it is, e.g. under a tower still to be
    rebuilt). If no grasp allows that, the most upright grasp that works now is taken (a Place
    may come first). ``avoid``: palm positions (x-z) of the other hand, kept ``separation`` away.
    """
    for anticipate in (2, 1, 0):
        try:
            return _grasp(arm, move, scene, problem, seed, clearance, separation, avoid, anticipate)
        except KeyframeError as exc:
            if not anticipate:
                raise exc


def _grasp(arm, move, scene, problem, seed, clearance, separation, avoid, anticipate: int):
    """``anticipate``: 2 = the Fix among the target and current blocks, 1 = among the target
    blocks, 0 = not anticipated."""
    obj = scene.block(move.obj)
    held_names = (move.obj, *move.carried)
    deltas = [0.0]
    if anticipate:
        d = wrap(problem.target.block(move.obj).pose.angle - obj.pose.angle)
        deltas = [d]
        if not move.carried:  # a lone box looks the same turned half a revolution
            deltas.append(wrap(d + math.pi))
        deltas = [x for x in deltas if abs(x) <= 2 * MAX_TILT]
    candidates: list[tuple[float, float, float, float]] = []
    for offsets, steps in (_COARSE_GRID, _FINE_GRID):
        tier = []
        for delta in deltas:
            for s in offsets:
                for step in steps:
                    phi = -delta / 2 + step
                    phi_after = phi + delta
                    if abs(phi) > MAX_TILT or abs(phi_after) > MAX_TILT:
                        continue
                    cost = max(abs(phi), abs(phi_after)) + 2 * abs(s)
                    tier.append((cost, s, phi, delta))
        tried = set(candidates)
        candidates += sorted(c for c in tier if c not in tried)
    goal_outline = problem.target.block(move.obj).corners()
    staying = [
        b
        for b in scene.blocks
        if anticipate == 2
        and b.name not in held_names
        and contact(b.corners(), goal_outline).gap >= -TIE
    ]
    reason = f"no grasp of {move.obj} within the hand's tilt range"
    for _, s, phi, delta in candidates:
        cx, cz = local_point(obj.pose, 0.0, s)
        hand = Pose(float(cx), float(cz), phi)
        blocker = hand_blocker(hand, scene.blocks, clearance)
        if blocker is not None:
            reason = f"the hand cannot grasp {move.obj}: its palm or wrist hits {blocker}"
            continue
        if any(np.linalg.norm(probes(hand)[0][0] - p) < separation for p in avoid):
            reason = f"the hand cannot grasp {move.obj}: the other hand is in the way"
            continue
        grasp = Grasp(
            move.obj,
            tuple((n, relative(hand, scene.block(n).pose)) for n in held_names),
        )
        after = None
        if anticipate:
            target = problem.target.block(move.obj).pose
            after = grasp.hand_for(Pose(target.x, target.z, obj.pose.angle + delta))
            placed = grasp.poses(after)
            target_others = [b for b in problem.target.blocks if b.name not in placed]
            target_held = [scene.block(n).moved(p) for n, p in placed.items()]
            blocker = hand_blocker(after, target_others + target_held + staying, clearance)
            if blocker is not None:
                reason = f"the hand cannot fix {move.obj} there: its palm or wrist hits {blocker}"
                continue
        q = _ik(arm, hand, seed)
        if q is None:
            reason = f"inverse kinematics finds no {arm} pose to grasp {move.obj}"
            continue
        if after is not None and _ik(arm, after, np.array(q), loaded=True) is None:
            reason = f"inverse kinematics finds no {arm} pose to fix {move.obj}"
            continue
        return Keyframe(hand, q, grasp)
    raise KeyframeError(reason)


def release_keyframe(
    arm: str,
    move: Move,
    grasp: Grasp,
    scene: Scene,
    problem: Problem,
    seed: np.ndarray,
    clearance: float,
    place_gap: float,
    in_flight: frozenset[str] = frozenset(),
    done: tuple[Keyframe, ...] = (),
) -> Keyframe:
    """The keyframe of Place/Fix: where the held blocks go and the hand pose that puts them there.

    ``scene`` holds the held blocks at the hand's current pose; ``place_gap`` is the free space kept
    around a block placed on the table; ``in_flight``: blocks the other hand is moving at the
    same time (their current poses are about to change, so they block nothing, unless ``done``
    has put them at their new places). ``done``: the keyframes the other hand reaches at the
    same time (chosen first): a parking place keeps the blocks clear of its palm and wrist
    there, and this hand clear of the blocks they release.
    """
    # A block the other hand releases at the same time, already at its new place in ``scene``,
    # blocks like any other.
    released = {n for kf in done for n, _ in kf.placed}
    held = set(grasp.names) | (in_flight - released)
    others = [b for b in scene.blocks if b.name not in held]
    tol = scene.tolerances
    goals, what = _release_goals(move, grasp, scene, problem)
    reason = default = f"no free place to {what}"
    for goal in goals:
        hand = grasp.hand_for(goal)
        if abs(wrap(hand.angle)) > MAX_TILT:
            # a more telling reason from a goal tried before stands
            if reason == default:
                reason = f"the hand would have to tilt past {MAX_TILT} rad to {what}"
            continue
        placed = grasp.poses(hand)
        if move.kind == "place" and move.support == TABLE:
            # A parking place keeps clear of the blocks and of every block's target place but
            # its own (a passenger parked on its own target is fine, on another's is not).
            blocker = _overlap(placed, scene, held, place_gap) or next(
                (
                    b
                    for n, p in placed.items()
                    if (b := _overlap({n: p}, problem.target, {n}, place_gap)) is not None
                ),
                None,
            )
            hit = next(
                (
                    n
                    for kf in done
                    for n, p in placed.items()
                    if hand_blocker(kf.hand, [scene.block(n).moved(p)], clearance)
                ),
                None,
            )
            if blocker is None and hit is not None:
                reason = f"cannot {what}: {hit} would hit the other hand"
                continue
        else:
            blocker = _overlap(placed, scene, held, -tol.penetration - 1e-3)
        if blocker is not None:
            reason = f"cannot {what}: it would overlap {blocker}"
            continue
        moved = [scene.block(n).moved(p) for n, p in placed.items()]
        blocker = hand_blocker(hand, others + moved, clearance)
        if blocker is not None:
            reason = f"cannot {what}: the palm or wrist hits {blocker}"
            continue
        q = _ik(arm, hand, seed, loaded=True)
        if q is None:
            reason = f"inverse kinematics finds no {arm} pose to {what}"
            continue
        return Keyframe(hand, q, None, tuple(placed.items()))
    raise KeyframeError(reason)


def _release_goals(
    move: Move, grasp: Grasp, scene: Scene, problem: Problem
) -> tuple[list[Pose], str]:
    """The poses of ``move.obj`` that a Place/Fix tries, best first, and what the move does
    (for the reasons): the target pose (a lone box either way round, the one with the least
    tilt first), the table places nearest the block's current place, or on top of the support."""
    obj = scene.block(move.obj)
    if move.kind == "fix":
        target = problem.target.block(move.obj).pose
        # A lone box looks the same turned half a revolution: of the two turns, the one the
        # hand reaches with the least tilt first.
        turns = (0.0, math.pi) if len(grasp.held) == 1 else (0.0,)
        goals = sorted(
            (Pose(target.x, target.z, target.angle + k) for k in turns),
            key=lambda pose: abs(wrap(grasp.hand_for(pose).angle)),
        )
        what = f"fix {move.obj}"
    elif move.support == TABLE:
        angle = stable_angles(obj.pose.angle)[0]
        table = scene.table
        x_min = table.x_min + _extent(obj, angle, np.array([1.0, 0.0]))
        x_max = table.x_max - _extent(obj, angle, np.array([1.0, 0.0]))
        z = _extent(obj, angle, np.array([0.0, 1.0]))
        xs = np.arange(x_min, x_max + 1e-9, _PLACE_STEP)  # x_max included
        xs = xs[nearest_first(np.abs(xs - obj.pose.x))]
        goals = [Pose(float(x), z, angle) for x in xs]
        what = f"place {move.obj} on the table"
    else:
        if move.support not in scene.names:
            raise KeyframeError(f"cannot place {move.obj} on unknown {move.support!r}")
        goals = [on_top_pose(obj, scene.block(move.support))]
        what = f"place {move.obj} on {move.support}"
    return goals, what
