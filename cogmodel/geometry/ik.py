"""Inverse kinematics: damped least squares on DART's Jacobians, warm-started and cached.

One arm at a time (the arms share no joints); both live in the same skeleton. A goal is a grasp
centre position and an end-effector rotation. From a given seed (the arm's current joints) the
solver first follows the hand's straight path to the goal, so that it returns the solution
connected to the current posture, one a trajectory can reach without a wrist flip. Results are
cached by the exact content of goal and seed, so the many plans that share a keyframe pay for
it once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cogmodel.geometry.robot import LEFT, robot

#: Convergence: grasp centre within 0.1 mm and orientation within 1 mrad of the goal.
POSITION_TOLERANCE = 1e-4
ROTATION_TOLERANCE = 1e-3
#: Measured over the minimal plans of the 34 problems: converged solves take 4 iterations
#: (median), 23 (99th percentile), 52 at most; a goal still missed after 60 is not reached.
_MAX_ITERATIONS = 60
_STALL_WINDOW = 10
_DAMPING = 0.02
_DAMPING_MATRIX = _DAMPING**2 * np.eye(6)
#: Orientation weighted less (0.1 m per rad) than position, so that position converges first.
_WEIGHTS = np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0])


@dataclass(frozen=True)
class IKResult:
    """The arm's six joint angles (rad), whether they reach the goal, and the residual errors."""

    q: tuple[float, ...]
    ok: bool
    position_error: float
    rotation_error: float


def rotation_error(goal: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Axis-angle vector (world frame) that rotates ``current`` onto ``goal``."""
    # Scalar maths on Python floats: this runs in every IK iteration, where numpy's per-call
    # overhead on 3 x 3 matrices costs more than the arithmetic.
    r = goal @ current.T
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r.tolist()
    angle = math.acos(min(1.0, max(-1.0, (r00 + r11 + r22 - 1.0) / 2.0)))
    axis = np.array([r21 - r12, r02 - r20, r10 - r01])
    sin = math.sin(angle)
    if sin > 1e-6:
        return axis * (angle / (2.0 * sin))
    if angle < 1e-3:
        return axis / 2.0
    # Near pi: the axis is the dominant column of r + I.
    m = (r + np.eye(3)) / 2.0
    k = int(np.argmax(np.diag(m)))
    v = m[:, k] / np.sqrt(max(m[k, k], 1e-12))
    return v * angle


def _solve(arm: str, position: np.ndarray, rotation: np.ndarray, seed: np.ndarray) -> IKResult:
    rob = robot()
    dofs = rob.arm_dofs(arm)
    lo, hi = rob.lower[dofs], rob.upper[dofs]
    q = rob.home()
    q[dofs] = np.minimum(np.maximum(seed, lo), hi)
    ep = er = np.inf
    history: list[float] = []
    for _ in range(_MAX_ITERATIONS):
        p, rot, ja, jl = rob.kinematics(q, arm)
        e = np.concatenate([rotation_error(rotation, rot), position - p])
        er, ep = math.sqrt(e[:3] @ e[:3]), math.sqrt(e[3:] @ e[3:])
        if ep < POSITION_TOLERANCE and er < ROTATION_TOLERANCE:
            break
        # Stalled: ten iterations gained less than a tenth (a goal out of reach of this branch).
        history.append(ep + 0.1 * er)
        if len(history) > _STALL_WINDOW and history[-1] > 0.9 * history[-1 - _STALL_WINDOW]:
            break
        jw, ew = np.concatenate([ja, jl]) * _WEIGHTS[:, None], e * _WEIGHTS
        dq = jw.T @ np.linalg.solve(jw @ jw.T + _DAMPING_MATRIX, ew)
        step = float(np.abs(dq).max())
        if step > 0.4:
            dq *= 0.4 / step
        q[dofs] = np.minimum(np.maximum(q[dofs] + dq, lo), hi)
    return IKResult(
        tuple(float(v) for v in q[dofs]),
        ep < POSITION_TOLERANCE and er < ROTATION_TOLERANCE,
        ep,
        er,
    )


#: The straight path is followed in steps of at most this much hand travel (m) and turn (rad),
#: and at most ``_FOLLOW_STEPS`` of them: short moves (waypoints) take a single step.
_FOLLOW_STRIDE = (0.08, 0.5)
_FOLLOW_STEPS = 4


def _follow(arm: str, position: np.ndarray, rotation: np.ndarray, seed: np.ndarray) -> IKResult:
    """:func:`_solve` along the straight path (position, and rotation about one axis) from the
    seed's hand pose to the goal, each intermediate goal warm-started by the last solution."""
    rob = robot()
    q = rob.home()
    q[rob.arm_dofs(arm)] = seed
    p0, r0 = rob.hand_pose(q, arm)
    w = rotation_error(rotation, r0)
    travel = max(
        float(np.linalg.norm(position - p0)) / _FOLLOW_STRIDE[0],
        float(np.linalg.norm(w)) / _FOLLOW_STRIDE[1],
    )
    n_steps = min(_FOLLOW_STEPS, max(1, int(np.ceil(travel))))
    res = None
    for k in range(1, n_steps + 1):
        s = k / n_steps
        goal = rotation if k == n_steps else _exp(s * w) @ r0
        res = _solve(arm, p0 + s * (position - p0), goal, seed)
        if not res.ok:
            return res
        seed = np.array(res.q)
    assert res is not None
    return res


def _exp(w: np.ndarray) -> np.ndarray:
    """The rotation matrix of an axis-angle vector (Rodrigues)."""
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        return np.eye(3)
    k = w / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


@lru_cache(maxsize=65536)
def _cached(
    arm: str,
    goal: tuple[float, ...],
    seeds: tuple[tuple[float, ...], ...],
    follow: bool,
    keep_fingers: bool,
) -> IKResult:
    position = np.array(goal[:3])
    rotation = np.array(goal[3:]).reshape(3, 3)
    # The two fingers are alike: turning the hand half a revolution about its approach axis
    # gives the same grasp, so either rotation is a solution.
    flipped = rotation @ np.diag([-1.0, -1.0, 1.0])
    rob = robot()
    q = rob.home()
    q[rob.arm_dofs(arm)] = seeds[0]
    closing = rob.hand_pose(q, arm)[1][:, 1]
    if keep_fingers:
        # A loaded hand cannot swap its fingers: the block would turn half a revolution.
        rotation = rotation if rotation[:, 1] @ closing >= 0 else flipped
    best: IKResult | None = None
    for n, seed in enumerate(seeds):
        q = rob.home()
        q[rob.arm_dofs(arm)] = seed
        current = rob.hand_pose(q, arm)[1]
        goals = [rotation] if keep_fingers else [rotation, flipped]
        goals.sort(key=lambda g: -float(np.trace(g @ current.T)))
        # From the caller's seed (the arm's current joints), first follow the hand's path: the
        # solution connected to where the arm is, not one across a wrist flip.
        tries = [(_follow, g) for g in goals] if follow and n == 0 else []
        for solve, g in [*tries, *((_solve, g) for g in goals)]:
            res = solve(arm, position, g, np.array(seed))
            if res.ok:
                return _nearest_equivalent(arm, res, np.array(seeds[0]), keep_fingers)
            if best is None or res.position_error < best.position_error:
                best = res
    assert best is not None
    return best


def _nearest_equivalent(
    arm: str, res: IKResult, seed: np.ndarray, keep_fingers: bool = False
) -> IKResult:
    """Of the joint vectors that give the same grasp, the one nearest to ``seed``.

    The wrist (elbow roll, wrist pitch, wrist roll) is a roll-pitch-roll chain whose axes meet
    at the wrist, so (r1, p, r2) and (r1 + pi, -p, r2 + pi) place the hand identically; and a
    half turn of the wrist roll swaps the two alike fingers (not allowed with ``keep_fingers``).
    Picking the nearest avoids wrist flips that no motion could follow.
    """
    rob = robot()
    dofs = rob.arm_dofs(arm)
    q = np.array(res.q)
    shifts = _EQUIVALENT_SHIFTS[keep_fingers]
    c = np.tile(q, (len(shifts), 1))
    c[:, 3] += shifts[:, 0] * np.pi
    c[:, 4] *= shifts[:, 1]
    c[:, 5] += shifts[:, 2] * np.pi
    within = np.all((c >= rob.lower[dofs]) & (c <= rob.upper[dofs]), axis=1)
    d = np.where(within, np.max(np.abs(c - seed), axis=1), np.inf)
    i = int(np.argmin(d))  # the first of equals: q itself unless another is strictly nearer
    best = c[i] if d[i] < float(np.max(np.abs(q - seed))) else q
    return IKResult(tuple(float(v) for v in best), res.ok, res.position_error, res.rotation_error)


def _shifts(keep_fingers: bool) -> np.ndarray:
    """(elbow roll in pi, wrist pitch sign, wrist roll in pi) of the equivalent joint vectors."""
    return np.array(
        [
            (flip + 2 * k1, -1.0 if flip else 1.0, flip + k2)
            for flip in (0, 1)
            for k1 in (-1, 0, 1)
            for k2 in ((-2, 0, 2) if keep_fingers else (-2, -1, 0, 1, 2))
        ]
    )


_EQUIVALENT_SHIFTS = {keep: _shifts(keep) for keep in (False, True)}


def _seeds(arm: str) -> tuple[tuple[float, ...], ...]:
    """Fallback seeds: elbow-up postures reaching in front of, across and away from the body."""
    side = 1.0 if arm == LEFT else -1.0
    return tuple(
        (side * yaw, pitch, flex, 0.0, wrist, side * roll)
        for yaw, pitch, flex, wrist, roll in (
            (0.25, -0.9, 1.9, 0.6, 1.8),
            (-0.6, -0.2, 1.2, 0.6, 2.3),
            (0.6, -0.2, 1.2, 0.6, 1.0),
            (-0.9, 0.1, 0.6, 0.9, 2.5),
        )
    )


def solve_ik(
    arm: str,
    position: np.ndarray,
    rotation: np.ndarray,
    seed: np.ndarray | None = None,
    keep_fingers: bool = False,
    follow: bool = True,
) -> IKResult:
    """Joint angles of ``arm`` that put its grasp centre at ``position`` with ``rotation``.

    ``seed`` (the arm's current six angles) is tried first -- following the hand's straight path
    from there, then directly -- then fixed fallback seeds; the first converged solution wins,
    else the closest failure is returned with ``ok=False``. An empty hand may reach the goal
    with its fingers swapped (the same grasp); ``keep_fingers`` (a hand holding blocks, with a
    ``seed``) keeps each finger on its side of the block. ``follow=False`` skips the path
    following, for a seed that is only a guess of the posture (not where the arm is).
    """
    goal = tuple(np.round(np.concatenate([position, rotation.ravel()]), 9).tolist())
    seeds = _seeds(arm)
    if seed is not None:
        seeds = (tuple(np.round(np.asarray(seed, dtype=float), 9).tolist()), *seeds)
    return _cached(arm, goal, seeds, follow and seed is not None, keep_fingers and seed is not None)
