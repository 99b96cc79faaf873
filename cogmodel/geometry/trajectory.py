"""Trajectories between keyframes: convex programs (cvxpy + Clarabel) in sequence (SCP).

For one timestamp, the moving arms' joint positions over ``T`` steps are the variables. Each
iteration solves a quadratic program around the previous trajectory:

* minimise the squared joint accelerations (the start and end repeated, KOMO's prefix, so the
  motion starts and ends at rest), plus a penalty keeping a loaded hand's closing axis along
  world y, so that held blocks stay in the image plane (checked: at most ``out_of_plane`` rad);
* joint position and velocity limits; the start fixed; a trust region around the last iterate;
* forward kinematics linearised with DART's Jacobians: the hand at its keyframe pose at the end
  (position and orientation), and at a depart and an arrive waypoint (lift off / approach along
  the grasp direction) ``k`` steps from either end;
* linearised half-spaces keeping the palm and wrist spheres (``clearance`` away), and every
  corner of each held block (``tolerance`` away, so that linearisation errors stay within it),
  out of the blocks on the table and above the table, and the fingertips above the table (they
  close on a block's front and back faces, so they pass in front of and behind the blocks in
  the image plane and cannot touch them); blocks a held block touches at the start
  (or end) are exempt for the first (last) ``k`` steps, when it lifts off (sets down);
* when both hands move: the two palms at least ``separation`` apart, the blocks they hold apart,
  and each palm and wrist out of the blocks the other hand holds (``clearance`` away), each row
  linearised in both arms' joints (exempt near an end where they touch there). A palm or wrist
  that would end inside the other hand's block (the keyframes conflict) makes the segment
  infeasible at once.

While the linearised program is feasible, each iteration takes its solution. When it is not
(typically a guess that takes one hand through the other hand's load), the guess goes on with
the program's elastic form: every collision row may be violated at an exact L1 price, and a
loaded hand's tilt beyond half the allowed one too, under a trust region that a merit function
(the elastic objective at the true kinematics) controls, as in TrajOpt: a step that achieves
less than a tenth of its predicted decrease is not taken and the region halves; one that
achieves three quarters of it widens the region. A guess whose worst error (a violation or the
end-effector's) stalls, falling by less than a fifth in two steps taken, is left for the next.

Each QP solution gets a second-order correction (``_restore``): Gauss-Newton steps put the
waypoints and the end back on their targets, spread over the path with least squared
acceleration, so that the linearisation error of the end conditions does not cost another QP.
It stops when the true (not linearised) end-effector and waypoint errors are below
``tolerance`` (1 mm) and no constraint is violated by more than it; else, after
``max_iterations``, that initial guess has failed. The guesses (``_guesses``) are piecewise
linear in the joints through the waypoints and a via point above the obstacles; for two
loaded hands, the via points may first be moved so that the hands with their loads pass each
other, one above the other or side by side (see ``_passing_options``; an option whose moved
via points are out of reach goes without any, see ``_joint_path``); a guess whose via point
may lie on an IK branch a little farther away is tried too (see ``_VIA_DEVIATIONS``). The
guesses of a segment share twice one guess's iterations, and only when every guess tried fails
is the segment infeasible, with the first guess's reason. Programs are built once per
structure (moving arms, held blocks, obstacles, waypoints) with cvxpy Parameters and re-solved;
whole segments are cached by their (hashable) inputs, with their effort and work.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import cache, lru_cache

import cvxpy as cp
import numpy as np
from scipy import sparse

from cogmodel.geometry import qp
from cogmodel.geometry.collision import (
    TABLE_OBSTACLE,
    Obstacle,
    point_clearances,
    polygon_clearance,
    polygon_clearances,
)
from cogmodel.geometry.effort import trajectory_effort
from cogmodel.geometry.frames import compose, hand_goal, planar_hand, shifted
from cogmodel.geometry.ik import rotation_error, solve_ik
from cogmodel.geometry.robot import ARMS, robot
from cogmodel.scene import Block, Pose

_ACTIVATION = 0.05  # m: obstacles farther than this from a probe get no constraint row
_NEAREST = 2  # obstacles constrained per probe and step
#: Bound of a void collision row (0 >= -1, with its elastic slack: dropped before Clarabel sees
#: the program, see :func:`cogmodel.geometry.qp.reduce`).
_VOID = -1.0
_PLANAR_WEIGHT = 1.0
#: Price per metre of a violated collision row in the elastic program: far above what a
#: millimetre of clearance is worth to the smoothness cost, so that it only violates a row it
#: cannot meet within the trust region.
_ELASTIC_PRICE = 1000.0
_TILT_FREE = 0.5  # share of the allowed tilt that the elastic program leaves unpriced


@dataclass(frozen=True)
class TrajectorySettings:
    """Discretisation and tolerances of a segment. Times in s, lengths in m, angles in rad."""

    steps: int = 20
    duration: float = 1.0
    waypoint_steps: int = 3
    clearance: float = 0.005
    #: Least distance between the two palm centres: two palm radii plus the clearance. The palm
    #: spheres stand for hands 3 cm thick in the image plane, so both hands can grasp two
    #: neighbouring blocks at once (centres 5 cm apart), as people do.
    separation: float = 0.045
    tolerance: float = 1e-3
    out_of_plane: float = 0.1
    max_iterations: int = 12
    trust_region: float = 0.3

    @property
    def dt(self) -> float:
        return self.duration / self.steps


@dataclass(frozen=True)
class ArmMotion:
    """One arm's part of a segment: joints from ``start`` to ``goal`` (keyframe IK solutions).

    ``held``: blocks rigidly carried, with their poses in the hand frame. ``depart`` and
    ``arrive``: x-z offsets of the hand at the waypoints from its start and goal (None: none).
    ``fingers``: finger openings (m) at start and goal.
    """

    arm: str
    start: tuple[float, ...]
    goal: tuple[float, ...]
    goal_hand: Pose
    held: tuple[tuple[Block, Pose], ...] = ()
    depart: tuple[float, float] | None = None
    arrive: tuple[float, float] | None = None
    fingers: tuple[float, float] = (0.04, 0.04)


@dataclass(frozen=True)
class SegmentSpec:
    """Everything a segment depends on (so that it can be cached by content)."""

    arms: tuple[ArmMotion, ...]
    q_start: tuple[float, ...]  # all 16 joints at the start (idle arms stay there)
    obstacles: tuple[Block, ...]  # blocks that stay put during the segment
    exempt: tuple[str, ...] = ()  # blocks disturbed by the move (resting on a held block)
    settings: TrajectorySettings = field(default_factory=TrajectorySettings)


@dataclass(frozen=True, eq=False)
class Segment:
    """The solved segment: joints (T+1, 16), planar hand poses per arm (T+1, 3) and block poses.

    ``effort`` (J s) and ``work`` (J) of a feasible segment are computed once, with it, so that
    a segment taken from the cache costs nothing (see :mod:`cogmodel.geometry.effort`).
    """

    ok: bool
    reason: str
    q: np.ndarray
    hands: dict[str, np.ndarray]
    blocks: dict[str, np.ndarray]
    iterations: int
    solve_seconds: float
    effort: float = 0.0
    work: float = 0.0


def _smoothness(T: int, n: int) -> sparse.csr_matrix:
    """Squared accelerations of the (T+1, n) joint path (row-major vector), the start and end
    repeated (KOMO's prefix, so that the motion starts and ends at rest), as one PSD matrix."""
    D = sparse.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(T - 1, T + 1)).tolil()
    ends = sparse.lil_matrix((2, T + 1))
    ends[0, 0], ends[0, 1], ends[1, T - 1], ends[1, T] = -1.0, 1.0, -1.0, 1.0
    D = sparse.vstack([D, ends]).tocsr()
    return sparse.kron(D.T @ D, sparse.identity(n)).tocsr()


def _repeat_rows(n: int, times: int) -> sparse.csr_matrix:
    """(n * times, n): each of n rows repeated ``times`` times in a row."""
    return sparse.kron(sparse.identity(n), np.ones((times, 1))).tocsr()


class _Program:
    """The parametrised QP for a structure; re-solved with new Parameter values each iteration.

    Written so that cvxpy hands Clarabel the QP as it is: the smoothness cost is one constant
    quadratic form of the joint vector, limits are two-sided linear rows (``abs`` would add an
    auxiliary variable per entry), and only the planarity residuals get auxiliary variables.
    """

    def __init__(self, n_arms: int, rows: int, depart: tuple[bool, ...], arrive, settings):
        T, k, n = settings.steps, settings.waypoint_steps, 6 * n_arms
        self.rows = rows  # collision rows per step
        self.solution: np.ndarray | None = None  # the joints (T+1, n) of the last solve
        self.objective = np.inf  # and its optimum
        self.x = cp.Variable((T + 1) * n)
        self.Q = cp.reshape(self.x, (T + 1, n), order="C")
        self.q0 = cp.Parameter(n)
        # Joint limits intersected with the trust region around the last iterate, per step.
        self.lo = cp.Parameter((T + 1, n))
        self.hi = cp.Parameter((T + 1, n))
        self.limits: tuple[np.ndarray, np.ndarray] = (np.empty(n), np.empty(n))
        self.end_A = [cp.Parameter((6, 6)) for _ in range(n_arms)]
        self.end_c = [cp.Parameter(6) for _ in range(n_arms)]
        self.dep_A = [cp.Parameter((3, 6)) if d else None for d in depart]
        self.dep_c = [cp.Parameter(3) if d else None for d in depart]
        self.arr_A = [cp.Parameter((3, 6)) if a else None for a in arrive]
        self.arr_c = [cp.Parameter(3) if a else None for a in arrive]
        # One Parameter per kind, sliced per step: fewer Parameters, less cvxpy overhead.
        m = 2 * n_arms
        self.G = cp.Parameter(((T - 1) * rows, n))
        self.h = cp.Parameter((T - 1) * rows)
        self.P = cp.Parameter(((T - 1) * m, n))
        self.p = cp.Parameter((T - 1) * m)
        Q = self.Q
        residual = cp.Variable((T - 1) * m)
        self.smoothness = _smoothness(T, n)
        self.out_of_plane = settings.out_of_plane
        objective = cp.quad_form(self.x, self.smoothness, assume_PSD=True) + (
            _PLANAR_WEIGHT * cp.sum_squares(residual)
        )
        vmax = robot().velocity[robot().arm_dofs("handL")]
        vstep = np.ones((T, 1)) @ (np.tile(vmax, n_arms) * settings.dt).reshape(1, n)
        step = Q[1:] - Q[:-1]
        cons = [
            Q[0] == self.q0,
            self.lo <= Q,
            self.hi >= Q,
            step <= vstep,
            step >= -vstep,
        ]
        for a in range(n_arms):
            sl = slice(6 * a, 6 * a + 6)
            cons.append(self.end_A[a] @ Q[T, sl] == self.end_c[a])
            if depart[a]:
                cons.append(self.dep_A[a] @ Q[k, sl] == self.dep_c[a])
            if arrive[a]:
                cons.append(self.arr_A[a] @ Q[T - k, sl] == self.arr_c[a])
        # Row r of G and P acts on the joints of its own step: one elementwise product with the
        # steps repeated, not a constraint per step (fewer constraints, less cvxpy overhead).
        inner = Q[1:T]
        cons.append(
            residual == cp.sum(cp.multiply(self.P, _repeat_rows(T - 1, m) @ inner), axis=1) - self.p
        )
        clearance = cp.sum(cp.multiply(self.G, _repeat_rows(T - 1, rows) @ inner), axis=1)
        self.problem = cp.Problem(cp.Minimize(objective), [*cons, clearance >= self.h])
        # Its elastic form (same Parameters): every collision row may be violated at an exact
        # L1 price, so that an iterate whose linearisation has no collision-free step within
        # the trust region still moves to the least-violating one (SNOPT's elastic mode).
        # Its planarity residuals are priced the same way beyond half the allowed tilt: else
        # the price makes turning a loaded hand out of the image plane (which its
        # linearisation underrates) the cheap way out of the collision rows.
        slack = cp.Variable((T - 1) * rows, nonneg=True)
        tilt = cp.Variable((T - 1) * m, nonneg=True)
        self.elastic = cp.Problem(
            cp.Minimize(objective + _ELASTIC_PRICE * (cp.sum(slack) + cp.sum(tilt))),
            [
                *cons,
                clearance + slack >= self.h,
                residual <= _TILT_FREE * settings.out_of_plane + tilt,
                residual >= -_TILT_FREE * settings.out_of_plane - tilt,
            ],
        )

    def solve(self, elastic: bool = False) -> str:
        """Solve at the current Parameter values (see :mod:`cogmodel.geometry.qp`): the status
        ("optimal", "infeasible", ...), with the joints (T+1, n) left in ``solution`` and the
        optimum in ``objective``."""
        out = qp.solve(self.elastic if elastic else self.problem, self.x)
        self.solution = None if out.value is None else out.value.reshape(self.Q.shape)
        self.objective = out.objective
        return out.status


@cache
def _program(n_arms: int, rows: int, depart, arrive, settings: TrajectorySettings) -> _Program:
    return _Program(n_arms, rows, depart, arrive, settings)


def _rows_per_arm(n_held: int, n_obstacles: int) -> int:
    """Collision rows per step of one moving arm: the palm and wrist each against the nearest
    obstacles (at most ``_NEAREST``) and the table; the fingertips against the table; each
    held block's 4 corners against the nearest obstacles and the table. Only obstacles that
    exist get rows: two loaded hands leave one block on the table, so rows for a second would
    always be void (a quarter of that program's rows)."""
    nearest = min(n_obstacles, _NEAREST)
    return 2 * (nearest + 1) + 1 + 4 * n_held * (nearest + 1)


def _skew(r: np.ndarray) -> np.ndarray:
    """Cross-product matrices of vectors r (..., 3): shape (..., 3, 3)."""
    z = np.zeros(r.shape[:-1])
    return np.stack(
        [
            np.stack([z, -r[..., 2], r[..., 1]], axis=-1),
            np.stack([r[..., 2], z, -r[..., 0]], axis=-1),
            np.stack([-r[..., 1], r[..., 0], z], axis=-1),
        ],
        axis=-2,
    )


def _probe_offsets() -> tuple[tuple[float, float], ...]:
    """Palm and wrist: (distance behind the grasp centre along the approach axis, radius)."""
    s = robot().spec
    return ((s.finger[0], s.palm_radius), (s.finger[0] + s.hand[0], s.wrist_radius))


def _held_corners(am: ArmMotion, hand: Pose) -> list[np.ndarray]:
    return [block.moved(compose(hand, rel)).corners() for block, rel in am.held]


def _contact_windows(spec: SegmentSpec, obstacles: list[Obstacle]):
    """For each arm and held block, the obstacles it touches at the start and at the end."""
    out = []
    for am in spec.arms:
        rob = robot()
        q = np.array(spec.q_start)
        start_hand = planar_hand(*rob.hand_pose(q, am.arm))
        per_block = []
        for c0, c1 in zip(
            _held_corners(am, start_hand), _held_corners(am, am.goal_hand), strict=True
        ):
            tol = 2e-3
            touching0 = {ob.name for ob in obstacles if polygon_clearance(c0, ob)[0] < tol}
            touching1 = {ob.name for ob in obstacles if polygon_clearance(c1, ob)[0] < tol}
            per_block.append((touching0, touching1))
        out.append(per_block)
    return out


def _pair_windows(spec: SegmentSpec) -> dict[tuple[int, int], tuple[bool, bool]]:
    """Pairs of blocks held by the two moving hands (indices into the flat list of held blocks),
    and whether they touch at the start and at the end (then they are exempt near that end)."""
    if len(spec.arms) != 2:
        return {}
    rob = robot()
    q = np.array(spec.q_start)
    flat0, flat1 = [], []
    for am in spec.arms:
        start = planar_hand(*rob.hand_pose(q, am.arm))
        flat0.append(_held_corners(am, start))
        flat1.append(_held_corners(am, am.goal_hand))
    n0 = len(spec.arms[0].held)
    out = {}
    for i in range(n0):
        for j in range(len(spec.arms[1].held)):
            t0 = polygon_clearance(flat0[0][i], Obstacle("", flat0[1][j]))[0] < 2e-3
            t1 = polygon_clearance(flat1[0][i], Obstacle("", flat1[1][j]))[0] < 2e-3
            out[(i, n0 + j)] = (t0, t1)
    return out


#: (arm, probe, other arm, its held block): a palm or wrist and a block the other hand holds.
CrossKey = tuple[int, int, int, int]


def _cross_windows(spec: SegmentSpec) -> tuple[dict[CrossKey, tuple[bool, bool]], str]:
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
    ends = _Iterate.kinematics(spec, np.array([spec.q_start, q_goal]))
    out, deepest = {}, (spec.settings.tolerance, "")
    for key in _cross_keys(spec):
        gap = ends.cross_clearance(key)[0]
        out[key] = (bool(gap[0] < 2e-3), bool(gap[1] < 2e-3))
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
        for i in range(len(_probe_offsets()))
        for j in range(len(spec.arms[1 - a].held))
    ]


class _ArmPath:
    """One moving arm along an iterate, every step t = 0..T at once.

    Grasp centre ``p`` (T+1, 3), rotation ``rot`` (T+1, 3, 3), angular and linear Jacobians
    ``ja``, ``jl`` (T+1, 3, 6), planar hand poses ``hand`` (T+1, 3); the palm and wrist probe
    centres ``probes`` (T+1, 2, 3) with their linear Jacobians ``probe_j`` (T+1, 2, 3, 6); per held
    block its corners (T+1, 4, 2) and their x-z Jacobians (T+1, 4, 2, 6).
    """

    def __init__(self, am: ArmMotion, Q: np.ndarray) -> None:
        rob = robot()
        self.dofs = rob.arm_dofs(am.arm)
        self.qa = Q[:, self.dofs]
        frames = [rob.kinematics(q, am.arm) for q in Q]
        self.p = np.array([f[0] for f in frames])
        self.rot = np.array([f[1] for f in frames])
        self.ja = np.array([f[2] for f in frames])
        self.jl = np.array([f[3] for f in frames])
        approach = self.rot[:, :, 2]
        self.hand = np.stack(
            [self.p[:, 0], self.p[:, 2], np.arctan2(approach[:, 0], -approach[:, 2])], axis=1
        )
        backs = np.array([back for back, _ in _probe_offsets()])
        offsets = -approach[:, None, :] * backs[None, :, None]  # (T+1, 2, 3)
        self.probes = self.p[:, None] + offsets
        self.probe_j = self.point_jacobians(offsets)
        self.corners, self.corner_j = [], []
        c, s = np.cos(self.hand[:, 2]), np.sin(self.hand[:, 2])
        for block, rel in am.held:
            angle = self.hand[:, 2] + rel.angle
            centre = self.hand[:, :2] + np.stack(
                [c * rel.x - s * rel.z, s * rel.x + c * rel.z], axis=1
            )
            hw, hh = block.width / 2, block.height / 2
            local = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
            ca, sa = np.cos(angle), np.sin(angle)
            rotation = np.stack([np.stack([ca, -sa], -1), np.stack([sa, ca], -1)], -2)
            corners = np.einsum("tij,kj->tki", rotation, local) + centre[:, None]
            r3 = (
                np.stack(
                    [
                        corners[..., 0],
                        np.broadcast_to(self.p[:, None, 1], corners.shape[:2]),
                        corners[..., 1],
                    ],
                    axis=-1,
                )
                - self.p[:, None]
            )
            self.corners.append(corners)
            self.corner_j.append(self.point_jacobians(r3)[:, :, [0, 2]])

    def point_jacobians(self, r: np.ndarray, steps: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Linear Jacobians (S, K, 3, 6) of points rigidly attached to the hand at world offsets
        ``r`` (S, K, 3) from the grasp centre at the given steps: v = jl qdot + omega x r."""
        return self.jl[steps, None] - np.einsum("tkij,tjc->tkic", _skew(r), self.ja[steps])


class _Iterate:
    """Kinematics and clearances of one trajectory iterate, computed once: the linearisation
    around it, its constraint violations and its end-effector errors all read them."""

    def __init__(self, spec: SegmentSpec, Q: np.ndarray, obstacles: list[Obstacle]) -> None:
        self.Q = Q
        self.rects = np.array([ob.corners for ob in obstacles]).reshape(-1, 4, 2)
        self.arms = [_ArmPath(am, Q) for am in spec.arms]
        m = len(self.rects)
        radii = np.array([radius for _, radius in _probe_offsets()])
        self.probe_gaps, self.probe_normals, self.held_gaps, self.held_normals = [], [], [], []
        for path in self.arms:
            if m:
                # (T+1, 2 probes, m obstacles)
                gaps, normals = point_clearances(
                    path.probes[:, :, None][..., [0, 2]], radii[:, None], self.rects
                )
                self.probe_gaps.append(gaps)
                self.probe_normals.append(normals)
            hg, hn = [], []
            for corners in path.corners:
                if m:
                    gaps, normals = polygon_clearances(corners[:, None], self.rects[None])
                else:
                    gaps, normals = np.zeros((len(Q), 0)), np.zeros((len(Q), 0, 2))
                hg.append(gaps)
                hn.append(normals)
            self.held_gaps.append(hg)
            self.held_normals.append(hn)
        rob = robot()
        moving = {am.arm for am in spec.arms}
        #: Palms of the arms that do not move in this segment (their joints are Q[0]'s).
        self.idle_palms = []
        for arm in ARMS:
            if arm not in moving:
                p, rot = rob.hand_pose(Q[0], arm)
                self.idle_palms.append(p - rot[:, 2] * _probe_offsets()[0][0])

    @classmethod
    def kinematics(cls, spec: SegmentSpec, Q: np.ndarray) -> _Iterate:
        """The arms' kinematics along ``Q`` without the obstacles: enough for the clearances
        between the two hands' loads."""
        return cls(spec, Q, [])

    def pair_clearance(self, pair: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Clearance (T+1,) and separating normal (T+1, 2) of two held blocks (flat indices)."""
        flat = [c for path in self.arms for c in path.corners]
        return polygon_clearances(flat[pair[0]], flat[pair[1]])

    def cross_clearance(self, key: CrossKey) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A palm or wrist against a block the other hand holds, per step: clearance (T+1,),
        separating normal (T+1, 2) and the block's point nearest the probe (T+1, 2)."""
        a, i, b, j = key
        centres = self.arms[a].probes[:, i][:, [0, 2]]
        rects = self.arms[b].corners[j]
        radius = _probe_offsets()[i][1]
        gap, normal = point_clearances(centres, np.full(len(centres), radius), rects)
        return gap, normal, centres - normal * (gap + radius)[:, None]


def _skip_masks(spec, obstacles, windows) -> list[list[np.ndarray]]:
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


def _assemble(spec, it: _Iterate, skips, pairs, cross, rows):
    """Collision and planarity rows of steps 1..T-1, linearised at the iterate: G (T-1, rows, n),
    h (T-1, rows), P (T-1, 2 arms, n), p (T-1, 2 arms)."""
    st = spec.settings
    T = st.steps
    n_arms = len(spec.arms)
    n = 6 * n_arms
    ts = np.arange(1, T)
    nt = len(ts)
    G = np.zeros((nt, rows, n))
    h = np.full((nt, rows), _VOID)
    P = np.zeros((nt, 2 * n_arms, n))
    pv = np.zeros((nt, 2 * n_arms))
    m = len(it.rects)
    r = 0

    def rows_from(jac: np.ndarray, normal: np.ndarray, gap: np.ndarray, margin, qa, sl, active):
        """Fill row r: normal . (J dq) >= margin - gap, where active (else a void row)."""
        nj = np.einsum("ti,tic->tc", normal, jac)
        G[:, r, sl] = np.where(active[:, None], nj, 0.0)
        h[:, r] = np.where(active, margin - gap + np.einsum("tc,tc->t", nj, qa), _VOID)

    for a, (am, path) in enumerate(zip(spec.arms, it.arms, strict=True)):
        sl = slice(6 * a, 6 * a + 6)
        qa = path.qa[ts]
        for i, (_, radius) in enumerate(_probe_offsets()):
            j2 = path.probe_j[ts, i][:, [0, 2]]
            if m:
                gaps = it.probe_gaps[a][ts, i]
                normals = it.probe_normals[a][ts, i]
                order = np.argsort(gaps, axis=1, kind="stable")[:, :_NEAREST]
                for slot in range(order.shape[1]):
                    ob = order[:, slot]
                    gap = gaps[np.arange(nt), ob]
                    rows_from(
                        j2,
                        normals[np.arange(nt), ob],
                        gap,
                        st.clearance,
                        qa,
                        sl,
                        gap < _ACTIVATION,
                    )
                    r += 1
            # Above the table: z - J_z dq >= radius + clearance.
            c_z = path.probes[ts, i, 2]
            G[:, r, sl] = j2[:, 1]
            h[:, r] = radius + st.clearance - c_z + np.einsum("tc,tc->t", j2[:, 1], qa)
            r += 1
        # The fingertips (at the grasp centre, either side of the image plane, so they pass the
        # blocks in front and behind) stay above the table top: z + J_z dq >= 0.
        tips_z = path.jl[ts, 2]
        G[:, r, sl] = tips_z
        h[:, r] = -path.p[ts, 2] + np.einsum("tc,tc->t", tips_z, qa)
        r += 1
        for b, (corners, cj) in enumerate(zip(path.corners, path.corner_j, strict=True)):
            corners, cj = corners[ts], cj[ts]
            skip = skips[a][b][ts]
            gaps = np.where(skip[:, :m], np.inf, it.held_gaps[a][b][ts])
            normals = it.held_normals[a][b][ts]
            order = np.argsort(gaps, axis=1, kind="stable")[:, :_NEAREST]
            for slot in range(order.shape[1]):
                ob = order[:, slot]
                gap = gaps[np.arange(nt), ob]
                normal = normals[np.arange(nt), ob]
                support = np.einsum("tcj,tj->tc", it.rects[ob], normal).max(axis=1)
                for c in range(4):
                    # normal . corner >= support + tolerance, linearised.
                    rows_from(
                        cj[:, c],
                        normal,
                        np.einsum("tj,tj->t", normal, corners[:, c]) - support,
                        st.tolerance,
                        qa,
                        sl,
                        gap < _ACTIVATION,
                    )
                    r += 1
            on_table = ~skip[:, m]
            for c in range(4):
                rows_from(
                    cj[:, c], np.tile([0.0, 1.0], (nt, 1)), corners[:, c, 1], 0.0, qa, sl, on_table
                )
                r += 1
        # Planarity of a loaded hand: the closing axis y_h stays on world y, so the held
        # blocks stay in the image plane; linearised via d(y_h) = omega x y_h.
        if am.held:
            y_h = path.rot[ts, :, 1]
            jw = -np.einsum("tij,tjc->tic", _skew(y_h), path.ja[ts])[:, [0, 2]]
            P[:, 2 * a : 2 * a + 2, sl] = jw
            pv[:, 2 * a : 2 * a + 2] = np.einsum("tic,tc->ti", jw, qa) - y_h[:, [0, 2]]
    # Blocks held by the two moving hands stay apart (unless they touch at that end).
    if pairs:
        flat = [
            (6 * a, path, b) for a, path in enumerate(it.arms) for b in range(len(path.corners))
        ]
        for (i, j), touch in pairs.items():
            (o0, p0, b0), (o1, p1, b1) = flat[i], flat[j]
            s0, s1 = slice(o0, o0 + 6), slice(o1, o1 + 6)
            gap, nrm = it.pair_clearance((i, j))
            gap, nrm = gap[ts], nrm[ts]
            active = (gap < _ACTIVATION) & ~_exempt_near_touch(touch, ts, st)
            cb, jb = p1.corners[b1][ts], p1.corner_j[b1][ts]
            star = np.argmax(np.einsum("tcj,tj->tc", cb, nrm), axis=1)
            cb_star = cb[np.arange(nt), star]
            nb = np.einsum("tj,tjc->tc", nrm, jb[np.arange(nt), star])
            ca, ja = p0.corners[b0][ts], p0.corner_j[b0][ts]
            q0, q1 = p0.qa[ts], p1.qa[ts]
            for c in range(4):
                na = np.einsum("tj,tjc->tc", nrm, ja[:, c])
                G[:, r, s0] = np.where(active[:, None], na, 0.0)
                G[:, r, s1] = np.where(active[:, None], -nb, 0.0)
                # Twice the margin of a single block's row: a pair row linearises both arms, so
                # its linearisation error is about the sum of two.
                value = (
                    2 * st.tolerance
                    - np.einsum("tj,tj->t", nrm, ca[:, c] - cb_star)
                    + np.einsum("tc,tc->t", na, q0)
                    - np.einsum("tc,tc->t", nb, q1)
                )
                h[:, r] = np.where(active, value, _VOID)
                r += 1
    # A palm or wrist stays out of the block the other moving hand holds: the probe and the
    # block's point nearest it, each linearised in its own arm's joints.
    for (a, i, b, j), touch in cross.items():
        gap, nrm, nearest = (v[ts] for v in it.cross_clearance((a, i, b, j)))
        active = (gap < _ACTIVATION) & ~_exempt_near_touch(touch, ts, st)
        pa, pb = it.arms[a], it.arms[b]
        grip = pb.p[ts]
        offset = np.stack([nearest[:, 0], grip[:, 1], nearest[:, 1]], axis=1) - grip
        jb = pb.point_jacobians(offset[:, None], ts)[:, 0][:, [0, 2]]
        na = np.einsum("tj,tjc->tc", nrm, pa.probe_j[ts, i][:, [0, 2]])
        nb = np.einsum("tj,tjc->tc", nrm, jb)
        G[:, r, 6 * a : 6 * a + 6] = np.where(active[:, None], na, 0.0)
        G[:, r, 6 * b : 6 * b + 6] = np.where(active[:, None], -nb, 0.0)
        value = (
            st.clearance
            - gap
            + np.einsum("tc,tc->t", na, pa.qa[ts])
            - np.einsum("tc,tc->t", nb, pb.qa[ts])
        )
        h[:, r] = np.where(active, value, _VOID)
        r += 1
    # Palm separation: between the two moving palms, or from the idle one.
    palm = [
        (6 * a, path.probes[ts, 0], path.probe_j[ts, 0], path.qa[ts])
        for a, path in enumerate(it.arms)
    ]
    others = [(None, np.broadcast_to(p, (nt, 3)), None, None) for p in it.idle_palms]
    (o0, c0, j0, q0), (o1, c1, j1, q1) = (palm + others)[:2]
    d = c0 - c1
    dist = np.linalg.norm(d, axis=1)
    nrm = d / np.maximum(dist, 1e-9)[:, None]
    active = dist < st.separation + _ACTIVATION
    n0 = np.einsum("ti,tic->tc", nrm, j0)
    G[:, r, o0 : o0 + 6] = np.where(active[:, None], n0, 0.0)
    value = st.separation - dist + np.einsum("tc,tc->t", n0, q0)
    if o1 is not None:
        n1 = np.einsum("ti,tic->tc", nrm, j1)
        G[:, r, o1 : o1 + 6] = np.where(active[:, None], -n1, 0.0)
        value = value - np.einsum("tc,tc->t", n1, q1)
    h[:, r] = np.where(active, value, _VOID)
    r += 1
    assert r == rows, (r, rows)
    return G, h, P, pv


def _exempt_near_touch(
    touch: tuple[bool, bool], ts: np.ndarray, st: TrajectorySettings
) -> np.ndarray:
    """Steps ``ts`` exempt from a row between two bodies that touch at the start (the first
    ``k`` steps, while they part) or at the end (the last ``k``, while they meet)."""
    k = st.waypoint_steps
    return (touch[0] & (ts <= k)) | (touch[1] & (ts >= st.steps - k))


def _held_depths(spec, it: _Iterate, pairs, cross):
    """How far the two moving hands' loads reach into each other at steps 1..T-1 (-inf where
    exempt): per pair of held blocks and per palm or wrist against the other hand's blocks,
    (depths (T-1,), what collides)."""
    ts = np.arange(1, spec.settings.steps)
    flat = [block.name for am in spec.arms for block, _ in am.held]
    found = []
    for key, touch in [*pairs.items(), *cross.items()]:
        exempt = _exempt_near_touch(touch, ts, spec.settings)
        if len(key) == 2:
            gap = it.pair_clearance(key)[0][ts]
            what = f"held blocks {flat[key[0]]} and {flat[key[1]]} collide"
        else:
            a, i, b, j = key
            gap = it.cross_clearance(key)[0][ts]
            part = "palm" if i == 0 else "wrist"
            what = f"{spec.arms[a].arm} {part} hits held block {spec.arms[b].held[j][0].name}"
        found.append((np.where(exempt, -np.inf, -gap), what))
    return found


def _violations(spec, it: _Iterate, obstacles, skips, pairs, cross) -> tuple[float, str]:
    """Largest true constraint violation (m) along the iterate's steps 1..T-1 and what it is."""
    st = spec.settings
    T = st.steps
    ts = np.arange(1, T)
    found: list[tuple[float, str]] = [(0.0, "")]
    names = [ob.name for ob in obstacles]
    for a, (am, path) in enumerate(zip(spec.arms, it.arms, strict=True)):
        for i, (_, radius) in enumerate(_probe_offsets()):
            label = f"{am.arm} {'palm' if i == 0 else 'wrist'}"
            found.append((float(np.max(radius - path.probes[ts, i, 2])), f"{label} hits the table"))
            if len(it.rects):
                gaps = it.probe_gaps[a][ts, i]
                t, j = np.unravel_index(np.argmin(gaps), gaps.shape)
                found.append((-float(gaps[t, j]), f"{label} hits {names[j]}"))
        tips = float(np.max(-path.p[ts, 2]))
        found.append((tips, f"{am.arm} fingertips hit the table"))
        for b, (block, _) in enumerate(am.held):
            skip = skips[a][b][ts]
            table = path.corners[b][ts, :, 1].min(axis=1)
            gaps = np.concatenate([it.held_gaps[a][b][ts], table[:, None]], axis=1)
            gaps = np.where(skip, np.inf, gaps)
            t, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            found.append(
                (-float(gaps[t, j]), f"held block {block.name} hits {[*names, 'table'][j]}")
            )
        if am.held:
            tilt = np.linalg.norm(np.cross(path.rot[ts, :, 1], [0.0, 1.0, 0.0]), axis=1).max()
            if tilt > st.out_of_plane:
                found.append((float(tilt), f"{am.arm} turns out of the image plane"))
    for depth, what in _held_depths(spec, it, pairs, cross):
        found.append((float(depth.max()), what))
    palms = [path.probes[ts, 0] for path in it.arms] + list(it.idle_palms)
    dist = float(np.min(np.linalg.norm(palms[0] - palms[1], axis=-1)))
    if st.separation - dist > st.tolerance:
        found.append((st.separation - dist, "the hands come too close"))
    return max(found, key=lambda f: f[0])


def _end_errors(spec, paths) -> tuple[float, list]:
    """True goal and waypoint errors of the moving arms, and their linearisations' targets:
    per arm (goal error (6,), depart error (3,) or None, arrive error (3,) or None).

    ``paths``: per moving arm, its grasp centres ``p`` and rotations ``rot`` by step (an
    :class:`_ArmPath`, or :class:`_EndPoses` where only the start, waypoints and end count)."""
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    rob = robot()
    worst = 0.0
    terms = []
    for am, path in zip(spec.arms, paths, strict=True):
        p_goal = hand_goal(am.goal_hand)[0]
        # The keyframe's own rotation: IK may have turned the symmetric hand half a revolution.
        q_goal = np.array(spec.q_start)
        q_goal[rob.arm_dofs(am.arm)] = am.goal
        r_goal = rob.hand_pose(q_goal, am.arm)[1]
        e_end = np.concatenate([rotation_error(r_goal, path.rot[T]), p_goal - path.p[T]])
        worst = max(worst, float(np.linalg.norm(e_end[3:])), 0.1 * float(np.linalg.norm(e_end[:3])))
        dep = arr = None
        if am.depart is not None:
            dep = path.p[0] + np.array([am.depart[0], 0.0, am.depart[1]]) - path.p[k]
            worst = max(worst, float(np.linalg.norm(dep)))
        if am.arrive is not None:
            arr = p_goal + np.array([am.arrive[0], 0.0, am.arrive[1]]) - path.p[T - k]
            worst = max(worst, float(np.linalg.norm(arr)))
        terms.append((e_end, dep, arr))
    return worst, terms


#: Largest joint deviation (rad) from halfway between the waypoints that a via point's IK
#: solution may have, per initial guess: a guess on another IK branch would swing the wrist, but
#: in a cramped scene the branch a little farther away may be the one that clears the blocks.
_VIA_DEVIATIONS = (1.2, 1.6)


def _guesses(spec: SegmentSpec, obstacles, pairs, cross) -> Iterator[np.ndarray]:
    """Initial guesses, best first: piecewise-linear joint paths through IK solutions of the
    waypoints and a via point above the obstacles. First the via points of the first passing
    option (see ``_passing_options``) with each of ``_VIA_DEVIATIONS``, then the other
    passing options of two loaded hands."""
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    rob = robot()
    tops = [float(ob.corners[:, 1].max()) for ob in obstacles if ob.corners is not None]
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
            (-float(c[:, 1].min() - dep.z) for c in _held_corners(am, dep)),
            default=0.0,
        )
        z_via = max(dep.z, arr.z, max(tops, default=0.0) + below + 0.03)
        plans.append((knots, Pose((dep.x + arr.x) / 2, z_via, (dep.angle + arr.angle) / 2)))

    def collides() -> bool:
        """Whether the via points as planned take a hand into the other hand's load."""
        guess = _Iterate.kinematics(spec, _joint_path(spec, plans, _VIA_DEVIATIONS[0]))
        return any(np.any(depth > 0.0) for depth, _ in _held_depths(spec, guess, pairs, cross))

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
    points = [np.concatenate(_held_corners(am, hand))]
    for back, radius in _probe_offsets():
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
        return np.concatenate(_held_corners(am, hand)).mean(axis=0)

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


@lru_cache(maxsize=8192)
def solve_segment(spec: SegmentSpec) -> Segment:
    """Solve one segment (cached by content: plans sharing a prefix share its segments)."""
    t0 = time.perf_counter()
    st = spec.settings
    rob = robot()
    held_names = {b.name for am in spec.arms for b, _ in am.held}
    obstacles = [
        Obstacle(b.name, b.corners())
        for b in spec.obstacles
        if b.name not in held_names and b.name not in spec.exempt
    ]
    skips = _skip_masks(spec, obstacles, _contact_windows(spec, [*obstacles, TABLE_OBSTACLE]))
    pairs = _pair_windows(spec)
    cross, overlap = _cross_windows(spec)
    if overlap:
        Q = np.tile(np.array(spec.q_start), (st.steps + 1, 1))
        return _segment(spec, Q, False, overlap, 0, time.perf_counter() - t0)
    rows = (
        sum(_rows_per_arm(len(am.held), len(obstacles)) for am in spec.arms)
        + 4 * len(pairs)
        + len(cross)
        + 1
    )
    prog = _program(
        len(spec.arms),
        rows,
        tuple(am.depart is not None for am in spec.arms),
        tuple(am.arrive is not None for am in spec.arms),
        st,
    )
    dofs = np.concatenate([rob.arm_dofs(am.arm) for am in spec.arms])
    prog.q0.value = np.array(spec.q_start)[dofs]
    prog.limits = (rob.lower[dofs], rob.upper[dofs])
    # Each distinct initial guess in turn; the first guess's failure is the recorded reason.
    # The guesses share a budget of iterations: a segment no guess can solve (most of them
    # infeasible for good) costs at most twice what one guess may take.
    first, guesses, budget = None, [], 2 * st.max_iterations
    for Q0 in _guesses(spec, obstacles, pairs, cross):
        if any(np.array_equal(Q0, g) for g in guesses):
            continue
        if budget <= 0:
            break
        guesses.append(Q0)
        ok, reason, Q, it = _scp(
            spec, prog, Q0, dofs, obstacles, skips, pairs, cross, min(budget, st.max_iterations)
        )
        budget -= it
        if ok:
            return _segment(spec, Q, True, "", it, time.perf_counter() - t0)
        first = first or (reason, Q, it)
    reason, Q, it = first
    return _segment(spec, Q, False, reason, it, time.perf_counter() - t0)


def _linearise(spec, prog: _Program, it: _Iterate, skips, pairs, cross, rows=None) -> tuple:
    """Set the program's Parameters to the linearisation around the iterate; return its
    collision and planarity rows (G, h, P, p), whose values at the iterate are exact (``rows``:
    those rows if already assembled)."""
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    _, terms = _end_errors(spec, it.arms)
    for a, (path, (e_end, dep, arr)) in enumerate(zip(it.arms, terms, strict=True)):
        A = np.vstack([path.ja[T], path.jl[T]])
        prog.end_A[a].value = A
        prog.end_c[a].value = A @ path.qa[T] + e_end
        if dep is not None:
            prog.dep_A[a].value = path.jl[k]
            prog.dep_c[a].value = path.jl[k] @ path.qa[k] + dep
        if arr is not None:
            prog.arr_A[a].value = path.jl[T - k]
            prog.arr_c[a].value = path.jl[T - k] @ path.qa[T - k] + arr
    G, h, P, p = rows or _assemble(spec, it, skips, pairs, cross, prog.rows)
    prog.G.value = G.reshape(-1, G.shape[2])
    prog.h.value = h.reshape(-1)
    prog.P.value = P.reshape(-1, P.shape[2])
    prog.p.value = p.reshape(-1)
    return G, h, P, p


def _merit(prog: _Program, qa: np.ndarray, rows: tuple) -> float:
    """The elastic program's objective with the true (not linearised) collision and planarity
    values of the iterate ``qa`` (T+1, n), read from its own linearisation ``rows``."""
    G, h, P, p = rows
    inner = qa[1:-1]
    x = qa.reshape(-1)
    violation = np.maximum(0.0, h - np.einsum("trn,tn->tr", G, inner)).sum()
    residual = np.einsum("tmn,tn->tm", P, inner) - p
    tilt = np.maximum(0.0, np.abs(residual) - _TILT_FREE * prog.out_of_plane).sum()
    return float(
        x @ (prog.smoothness @ x)
        + _PLANAR_WEIGHT * np.sum(residual**2)
        + _ELASTIC_PRICE * (violation + tilt)
    )


#: Trust-region control of the elastic phase: a step is taken if it achieves at least
#: ``_ACCEPT`` of the decrease of the merit that its program predicted (else the region shrinks
#: by ``_SHRINK`` and the program is solved again); one achieving ``_EXPAND`` of it grows the
#: region by ``_GROW``, up to the settings' trust region. A guess stalls (see ``_scp``) when its
#: worst error after ``_STALL`` steps taken is more than ``_STALL_RATIO`` of what it was.
_ACCEPT, _EXPAND = 0.1, 0.75
_SHRINK, _GROW = 0.5, 1.5
_SMALLEST_REGION = 0.01  # rad
_STALL, _STALL_RATIO = 2, 0.8


def _scp(spec, prog, Qfull, dofs, obstacles, skips, pairs, cross, max_iterations: int):
    """Sequential convex programming from the guess ``Qfull``: (ok, reason, Q, iterations).

    While the linearised program is feasible, each iteration takes its solution. Once it is
    not (a guess or an iterate whose linearisation has no collision-free step), the segment
    goes on with the elastic program under a trust region controlled by the merit (TrajOpt's
    scheme): a step that fails to decrease the true merit is not taken."""
    st = spec.settings
    reason = "not converged"
    it = _Iterate(spec, Qfull, obstacles)
    rows = _linearise(spec, prog, it, skips, pairs, cross)
    elastic, merit, region = False, 0.0, st.trust_region
    history: list[float] = []  # worst errors after the elastic steps taken
    for iteration in range(1, max_iterations + 1):
        qbar = Qfull[:, dofs]
        status = "infeasible"
        if not elastic:
            prog.lo.value = np.maximum(prog.limits[0], qbar - region)
            prog.hi.value = np.minimum(prog.limits[1], qbar + region)
            status = prog.solve()
            if status not in ("optimal", "optimal_inaccurate"):
                elastic, merit, region = True, _merit(prog, qbar, rows), region * _SHRINK
        # A guess far from feasible in what the elastic program keeps hard (e.g. too fast for
        # the velocity limits) may need a wider trust region: widened up to twice.
        for widen in range(3 if elastic else 0):
            prog.lo.value = np.maximum(prog.limits[0], qbar - region * 3**widen)
            prog.hi.value = np.minimum(prog.limits[1], qbar + region * 3**widen)
            status = prog.solve(elastic=True)
            if status in ("optimal", "optimal_inaccurate"):
                break
        if status not in ("optimal", "optimal_inaccurate"):
            reason = f"trajectory program {status} at iteration {iteration}"
            break
        trial = Qfull.copy()
        trial[:, dofs] = prog.solution
        trial = _restore(spec, trial, prog.limits, dofs)
        trial_it = _Iterate(spec, trial, obstacles)
        trial_rows = None
        if elastic:
            predicted = merit - prog.objective
            trial_rows = _assemble(spec, trial_it, skips, pairs, cross, prog.rows)
            trial_merit = _merit(prog, trial[:, dofs], trial_rows)
            if merit - trial_merit < _ACCEPT * predicted:
                region *= _SHRINK
                reason = f"not converged: no step decreases the merit after {iteration} iterations"
                if region < _SMALLEST_REGION:
                    break
                continue
            if merit - trial_merit > _EXPAND * predicted:
                region = min(region * _GROW, st.trust_region)
            merit = trial_merit
        Qfull, it = trial, trial_it
        err, _ = _end_errors(spec, it.arms)
        viol, what = _violations(spec, it, obstacles, skips, pairs, cross)
        if err < st.tolerance and viol < st.tolerance:
            return True, "", Qfull, iteration
        reason = f"not converged after {iteration} iterations: " + (
            f"end-effector error {err * 1000:.1f} mm" if err >= st.tolerance else what
        )
        if elastic:
            # A guess stuck in a local minimum (a palm held inside a block, say) is left for
            # the next one: its worst error (a violation or the end-effector's) fell by less
            # than a fifth in _STALL steps.
            worst = max(err, viol)
            history.append(worst)
            if len(history) > _STALL and worst > _STALL_RATIO * history[-1 - _STALL]:
                reason += f" (stalled after {iteration} iterations)"
                break
        rows = _linearise(spec, prog, it, skips, pairs, cross, trial_rows)
    return False, reason, Qfull, iteration


class _EndPoses:
    """Grasp centres, rotations and Jacobians of one arm at the steps its end conditions name
    (start, waypoints, end); the other steps stay zero. A few DART queries, not T + 1."""

    def __init__(self, am: ArmMotion, Q: np.ndarray, steps: tuple[int, ...]) -> None:
        rob = robot()
        self.p = np.zeros((len(Q), 3))
        self.rot = np.zeros((len(Q), 3, 3))
        self.ja = np.zeros((len(Q), 3, 6))
        self.jl = np.zeros((len(Q), 3, 6))
        for t in steps:
            self.p[t], self.rot[t], self.ja[t], self.jl[t] = rob.kinematics(Q[t], am.arm)


def _pinned_steps(am: ArmMotion, st: TrajectorySettings) -> tuple[int, ...]:
    """Steps whose hand position the end conditions fix: the waypoints and the end."""
    T, k = st.steps, st.waypoint_steps
    return tuple(
        t for t, on in ((k, am.depart is not None), (T - k, am.arrive is not None), (T, True)) if on
    )


@cache
def _spread(T: int, pinned: tuple[int, ...]) -> np.ndarray:
    """(T+1, len(pinned)): the joint path change of least squared acceleration that is zero at
    the start and one at a single pinned step (zero at the others), per pinned step."""
    S = _smoothness(T, 1).toarray()
    fixed = [0, *pinned]
    free = [t for t in range(T + 1) if t not in fixed]
    W = np.zeros((T + 1, len(pinned)))
    W[list(pinned), range(len(pinned))] = 1.0
    W[free] = -np.linalg.solve(S[np.ix_(free, free)], S[np.ix_(free, list(pinned))])
    return W


#: Gauss-Newton rounds of the correction below; one or two reach the IK tolerance.
_RESTORE_ROUNDS = 3


def _restore(spec: SegmentSpec, Q: np.ndarray, limits, dofs: np.ndarray) -> np.ndarray:
    """A second-order correction of a QP solution: the linearised end conditions leave errors of
    the order of the step squared (a millimetre or two at the waypoints), which would cost
    another QP. Each round moves every arm's pinned steps by the Gauss-Newton step onto their
    targets and spreads that change over the path with least squared acceleration (zero at the
    start). Kept only if it lowers the error and respects the joint and velocity limits."""
    st = spec.settings
    T = st.steps
    pinned = [_pinned_steps(am, st) for am in spec.arms]
    ends = [_EndPoses(am, Q, (0, *ps)) for am, ps in zip(spec.arms, pinned, strict=True)]
    err, terms = _end_errors(spec, ends)
    out = Q
    for _ in range(_RESTORE_ROUNDS):
        if err < st.tolerance / 10:
            break
        trial = out.copy()
        for am, ps, path, (e_end, dep, arr) in zip(spec.arms, pinned, ends, terms, strict=True):
            rows = []
            for t in ps:
                if t == T:
                    rows.append(np.linalg.lstsq(np.vstack([path.ja[T], path.jl[T]]), e_end)[0])
                else:  # a waypoint: the depart one k steps in, or the arrive one
                    waypoint = dep if t == st.waypoint_steps and dep is not None else arr
                    rows.append(np.linalg.pinv(path.jl[t]) @ waypoint)
            trial[:, robot().arm_dofs(am.arm)] += _spread(T, ps) @ np.array(rows)
        trial_ends = [
            _EndPoses(am, trial, (0, *ps)) for am, ps in zip(spec.arms, pinned, strict=True)
        ]
        trial_err, trial_terms = _end_errors(spec, trial_ends)
        if trial_err >= err:
            break
        out, ends, err, terms = trial, trial_ends, trial_err, trial_terms
    if out is Q:
        return Q
    qa = out[:, dofs]
    vmax = np.tile(robot().velocity[robot().arm_dofs("handL")], len(spec.arms)) * st.dt
    within = np.all(qa >= limits[0] - 1e-9) and np.all(qa <= limits[1] + 1e-9)
    if not within or np.any(np.abs(np.diff(qa, axis=0)) > vmax * (1 + 1e-9)):
        return Q
    return out


def _segment(spec, Q, ok, reason, iterations, seconds) -> Segment:
    rob = robot()
    hands = {}
    for arm in ("handL", "handR"):
        poses = [planar_hand(*rob.hand_pose(q, arm)) for q in Q]
        hands[arm] = np.array([(p.x, p.z, p.angle) for p in poses])
    blocks = {}
    for am in spec.arms:
        for block, rel in am.held:
            poses = [compose(Pose(*hp), rel) for hp in hands[am.arm]]
            blocks[block.name] = np.array([(p.x, p.z, p.angle) for p in poses])
    Q.setflags(write=False)
    effort = work = 0.0
    if ok:
        held = {b.name: (b, blocks[b.name]) for am in spec.arms for b, _ in am.held}
        effort, work = trajectory_effort(Q, spec.settings.dt, held)
    return Segment(ok, reason, Q, hands, blocks, iterations, seconds, effort, work)


__all__ = ["ArmMotion", "Segment", "SegmentSpec", "TrajectorySettings", "solve_segment"]
