"""Trajectories between keyframes: convex programs (cvxpy + Clarabel) in sequence (SCP).

For one timestamp, the moving arms' joint positions over ``T`` steps are the variables. Each
iteration solves a quadratic program around the previous trajectory:

* minimise the squared joint accelerations (the start and end repeated, KOMO's prefix, so the
  motion starts and ends at rest), plus a penalty keeping a loaded hand's closing axis along
  world y, so that held blocks stay in the image plane (checked: at most ``out_of_plane`` rad);
* joint position and velocity limits; the start fixed; a trust region around the last iterate
  (widened when the program is infeasible within it);
* forward kinematics linearised with DART's Jacobians: the hand at its keyframe pose at the end
  (position and orientation), and at a depart and an arrive waypoint (lift off / approach along
  the grasp direction) ``k`` steps from either end;
* linearised half-spaces keeping the palm and wrist spheres (``clearance`` away), and every
  corner of each held block (``tolerance`` away, so that linearisation errors stay within it),
  out of the blocks on the table and above the table; blocks a held block touches at the start
  (or end) are exempt for the first (last) ``k`` steps, when it lifts off (sets down);
* the two palms at least ``separation`` apart, linearised along the line between them, and the
  blocks held by two simultaneously moving hands kept apart by the same kind of half-space
  (each separating axis linearised in both arms' joints).

It stops when the true (not linearised) end-effector and waypoint errors are below
``tolerance`` (1 mm) and no constraint is violated by more than it; else, after
``max_iterations``, that initial guess has failed. The guess is piecewise linear in the joints
through the waypoints and a via point above the obstacles; when it fails, a guess whose via point
may lie on an IK branch a little farther away is tried (see ``_VIA_DEVIATIONS``), and only when
every guess fails is the segment infeasible, with the first guess's reason. Programs are built
once per structure (number of moving arms, held blocks, waypoints) with cvxpy Parameters and
re-solved; whole segments are cached by their (hashable) inputs, with their effort and work.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cache, lru_cache

import cvxpy as cp
import numpy as np

from cogmodel.geometry.collision import (
    TABLE_OBSTACLE,
    Obstacle,
    point_clearances,
    polygon_clearance,
)
from cogmodel.geometry.effort import trajectory_effort
from cogmodel.geometry.frames import compose, hand_goal, planar_hand
from cogmodel.geometry.ik import rotation_error, solve_ik
from cogmodel.geometry.robot import robot
from cogmodel.scene import Block, Pose

_ACTIVATION = 0.05  # m: obstacles farther than this from a probe get no constraint row
_NEAREST = 2  # obstacles constrained per probe and step
_PLANAR_WEIGHT = 1.0


@dataclass(frozen=True)
class TrajectorySettings:
    """Discretisation and tolerances of a segment. Times in s, lengths in m, angles in rad."""

    steps: int = 20
    duration: float = 1.0
    waypoint_steps: int = 3
    clearance: float = 0.005
    separation: float = 0.08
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


class _Program:
    """The parametrised QP for a structure; re-solved with new Parameter values each iteration."""

    def __init__(self, n_arms: int, rows: int, depart: tuple[bool, ...], arrive, settings):
        T, k, n = settings.steps, settings.waypoint_steps, 6 * n_arms
        self.Q = cp.Variable((T + 1, n))
        self.q0 = cp.Parameter(n)
        self.qbar = cp.Parameter((T + 1, n))
        self.delta = cp.Parameter(nonneg=True)
        self.lo = cp.Parameter(n)
        self.hi = cp.Parameter(n)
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
        acc = Q[2:] - 2 * Q[1:-1] + Q[:-2]
        planar = sum(
            cp.sum_squares(self.P[t * m : (t + 1) * m] @ Q[t + 1] - self.p[t * m : (t + 1) * m])
            for t in range(T - 1)
        )
        objective = (
            cp.sum_squares(acc)
            + cp.sum_squares(Q[1] - Q[0])
            + cp.sum_squares(Q[T] - Q[T - 1])
            + _PLANAR_WEIGHT * planar
        )
        vmax = robot().velocity[robot().arm_dofs("handL")]
        vstep = np.tile(vmax, n_arms) * settings.dt
        cons = [
            Q[0] == self.q0,
            self.lo <= Q,
            self.hi >= Q,
            cp.abs(Q[1:] - Q[:-1]) <= np.ones((T, 1)) @ vstep.reshape(1, n),
            cp.abs(Q - self.qbar) <= self.delta,
        ]
        for a in range(n_arms):
            sl = slice(6 * a, 6 * a + 6)
            cons.append(self.end_A[a] @ Q[T, sl] == self.end_c[a])
            if depart[a]:
                cons.append(self.dep_A[a] @ Q[k, sl] == self.dep_c[a])
            if arrive[a]:
                cons.append(self.arr_A[a] @ Q[T - k, sl] == self.arr_c[a])
        for t in range(T - 1):
            rs = slice(t * rows, (t + 1) * rows)
            cons.append(self.G[rs] @ Q[t + 1] >= self.h[rs])
        self.problem = cp.Problem(cp.Minimize(objective), cons)

    def solve(self) -> str:
        try:
            # No warm start: a reused Clarabel solver keeps internal state between solves, which
            # made results depend on the order plans were solved in (reports must not).
            self.problem.solve(solver=cp.CLARABEL, warm_start=False)
        except cp.error.SolverError as exc:
            return f"solver error: {exc}"
        return self.problem.status


@cache
def _program(n_arms: int, rows: int, depart, arrive, settings: TrajectorySettings) -> _Program:
    return _Program(n_arms, rows, depart, arrive, settings)


def _rows_per_arm(n_held: int) -> int:
    # palm and wrist: _NEAREST obstacle rows + 1 table row each; each held block: 4 corners
    # against _NEAREST obstacles and the table.
    return 2 * (_NEAREST + 1) + 4 * n_held * (_NEAREST + 1)


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


@dataclass
class _ArmState:
    """Kinematics of one arm at one step of the current iterate."""

    p: np.ndarray  # grasp centre, 3D
    rot: np.ndarray
    ja: np.ndarray  # 3 x 6
    jl: np.ndarray  # 3 x 6
    hand: Pose

    def point(self, r_world: np.ndarray) -> np.ndarray:
        """Linear Jacobian (3 x 6) of a point rigidly attached to the hand at offset r_world."""
        return self.jl - _skew(r_world) @ self.ja


def _kinematics(q: np.ndarray, arm: str) -> _ArmState:
    rob = robot()
    p, rot = rob.hand_pose(q, arm)
    ja, jl = rob.jacobian(q, arm)
    return _ArmState(p, rot, ja, jl, planar_hand(p, rot))


def _probe_clearances(kin: dict, rects: np.ndarray) -> dict:
    """Clearances (gaps, normals) of every palm and wrist sphere from every block, in one go."""
    if not len(rects):
        return {}
    keys, points, radii = [], [], []
    for (t, arm), ks in kin.items():
        for i, (back, radius) in enumerate(_probe_offsets()):
            keys.append((t, arm, i))
            points.append((ks.p - ks.rot[:, 2] * back)[[0, 2]])
            radii.append(radius)
    gaps, normals = point_clearances(np.array(points), np.array(radii), rects)
    return {key: (gaps[n], normals[n]) for n, key in enumerate(keys)}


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


def _assemble(spec, Qbar, obstacles, windows, pairs, rows):
    """Collision and planarity rows of every step, linearised at the iterate Qbar (T+1, 16)."""
    rects = np.array([ob.corners for ob in obstacles]).reshape(-1, 4, 2)
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    rob = robot()
    n_arms = len(spec.arms)
    n = 6 * n_arms
    probes = _probe_offsets()
    moving = {am.arm for am in spec.arms}
    idle = [a for a in ("handL", "handR") if a not in moving]
    idle_palms = []
    for a in idle:
        p, rot = rob.hand_pose(Qbar[0], a)
        idle_palms.append(p - rot[:, 2] * probes[0][0])
    kin = {(t, am.arm): _kinematics(Qbar[t], am.arm) for t in range(1, T) for am in spec.arms}
    clear = _probe_clearances(kin, rects)
    Gs, hs, Ps, ps = [], [], [], []
    for t in range(1, T):
        G = np.zeros((rows, n))
        h = np.full(rows, -1.0)
        P = np.zeros((2 * n_arms, n))
        pv = np.zeros(2 * n_arms)
        r = 0
        palms = []
        carried = []
        for a, am in enumerate(spec.arms):
            sl = slice(6 * a, 6 * a + 6)
            qa = Qbar[t][rob.arm_dofs(am.arm)]
            ks = kin[(t, am.arm)]
            approach = ks.rot[:, 2]
            for i, (back, radius) in enumerate(probes):
                centre = ks.p - approach * back
                jp = ks.point(centre - ks.p)
                if i == 0:
                    palms.append((centre, jp, sl, qa))
                c2 = centre[[0, 2]]
                j2 = jp[[0, 2]]
                if len(rects):
                    gaps, normals = clear[(t, am.arm, i)]
                    for i_ob in np.argsort(gaps, kind="stable")[:_NEAREST]:
                        if gaps[i_ob] < _ACTIVATION:
                            nj = normals[i_ob] @ j2
                            G[r, sl] = nj
                            h[r] = st.clearance - gaps[i_ob] + nj @ qa
                        r += 1
                r += max(0, _NEAREST - len(rects))
                G[r, sl] = j2[1]
                h[r] = radius + st.clearance - c2[1] + j2[1] @ qa
                r += 1
            for (touch0, touch1), corners in zip(
                windows[a], _held_corners(am, ks.hand), strict=True
            ):
                jc = [ks.point(np.array([c[0], ks.p[1], c[1]]) - ks.p)[[0, 2]] for c in corners]
                carried.append((sl, qa, corners, jc))
                skip = (touch0 if t <= k else set()) | (touch1 if t >= T - k else set())
                cand = [
                    (polygon_clearance(corners, ob), ob) for ob in obstacles if ob.name not in skip
                ]
                cand.sort(key=lambda gn: gn[0][0])
                for (gap, normal), ob in cand[:_NEAREST]:
                    if gap < _ACTIVATION:
                        support = ob.support(normal)
                        for c, j in zip(corners, jc, strict=True):
                            G[r, sl] = normal @ j
                            h[r] = st.tolerance + support - normal @ c + normal @ j @ qa
                            r += 1
                    else:
                        r += 4
                r += 4 * (_NEAREST - len(cand[:_NEAREST]))
                for c, j in zip(corners, jc, strict=True):
                    if "table" not in skip:
                        G[r, sl] = j[1]
                        h[r] = -c[1] + j[1] @ qa
                    r += 1
            # Planarity of a loaded hand: the closing axis y_h stays on world y, so the held
            # blocks stay in the image plane; linearised via d(y_h) = omega x y_h.
            if not am.held:
                continue
            y_h = ks.rot[:, 1]
            jw = -_skew(y_h) @ ks.ja  # d(y_h) = omega x y_h = -[y_h]x omega
            P[2 * a : 2 * a + 2, sl] = jw[[0, 2]]
            pv[2 * a : 2 * a + 2] = jw[[0, 2]] @ qa - np.array([y_h[0], y_h[2]])
        # Blocks held by the two moving hands stay apart (unless they touch at that end).
        for (i, j), (touch0, touch1) in pairs.items():
            s0, q0, ca, ja = carried[i]
            s1, q1, cb, jb = carried[j]
            gap, nrm = polygon_clearance(ca, Obstacle("", cb))
            if gap < _ACTIVATION and not (touch0 and t <= k) and not (touch1 and t >= T - k):
                star = int(np.argmax(cb @ nrm))
                for c, jac in zip(ca, ja, strict=True):
                    G[r, s0] = nrm @ jac
                    G[r, s1] = -nrm @ jb[star]
                    h[r] = (
                        st.tolerance
                        - (nrm @ c - nrm @ cb[star])
                        + nrm @ jac @ q0
                        - nrm @ jb[star] @ q1
                    )
                    r += 1
            else:
                r += 4
        # Palm separation: between the two moving palms, or from the idle one.
        if len(palms) == 2:
            (c0, j0, s0, q0), (c1, j1, s1, q1) = palms
            d = c0 - c1
            dist = float(np.linalg.norm(d))
            if dist < st.separation + _ACTIVATION:
                nrm = d / max(dist, 1e-9)
                G[r, s0] = nrm @ j0
                G[r, s1] = -nrm @ j1
                h[r] = st.separation - dist + nrm @ j0 @ q0 - nrm @ j1 @ q1
        else:
            c0, j0, s0, q0 = palms[0]
            for other in idle_palms:
                d = c0 - other
                dist = float(np.linalg.norm(d))
                if dist < st.separation + _ACTIVATION:
                    nrm = d / max(dist, 1e-9)
                    G[r, s0] = nrm @ j0
                    h[r] = st.separation - dist + nrm @ j0 @ q0
        r += 1
        assert r == rows, (r, rows)
        Gs.append(G)
        hs.append(h)
        Ps.append(P)
        ps.append(pv)
    return Gs, hs, Ps, ps


def _violations(spec, Q, obstacles, windows, pairs) -> tuple[float, str]:
    """Largest true constraint violation (m) along a trajectory and what it is."""
    rects = np.array([ob.corners for ob in obstacles]).reshape(-1, 4, 2)
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    rob = robot()
    probes = _probe_offsets()
    worst, what = 0.0, ""
    moving = [am.arm for am in spec.arms]
    kin = {(t, am.arm): _kinematics(Q[t], am.arm) for t in range(1, T) for am in spec.arms}
    clear = _probe_clearances(kin, rects)
    for t in range(1, T):
        palms = {}
        for a, am in enumerate(spec.arms):
            ks = kin[(t, am.arm)]
            approach = ks.rot[:, 2]
            for i, (back, radius) in enumerate(probes):
                centre = ks.p - approach * back
                if i == 0:
                    palms[am.arm] = centre
                label = f"{am.arm} {'palm' if i == 0 else 'wrist'}"
                if radius - centre[2] > worst:
                    worst, what = radius - centre[2], f"{label} hits the table"
                if len(rects):
                    gaps = clear[(t, am.arm, i)][0]
                    j = int(np.argmin(gaps))
                    if -gaps[j] > worst:
                        worst, what = -float(gaps[j]), f"{label} hits {obstacles[j].name}"
            for (touch0, touch1), corners, (block, _) in zip(
                windows[a], _held_corners(am, ks.hand), am.held, strict=True
            ):
                skip = (touch0 if t <= k else set()) | (touch1 if t >= T - k else set())
                for ob in [*obstacles, TABLE_OBSTACLE]:
                    if ob.name in skip:
                        continue
                    gap = polygon_clearance(corners, ob)[0]
                    if -gap > worst:
                        worst, what = -gap, f"held block {block.name} hits {ob.name}"
            tilt = float(np.linalg.norm(np.cross(ks.rot[:, 1], [0.0, 1.0, 0.0])))
            if am.held and tilt > st.out_of_plane and tilt > worst:
                worst, what = tilt, f"{am.arm} turns out of the image plane"
        if pairs:
            flat = [
                (am.held[i][0].name, c)
                for am in spec.arms
                for i, c in enumerate(_held_corners(am, kin[(t, am.arm)].hand))
            ]
            for (i, j), (touch0, touch1) in pairs.items():
                if (touch0 and t <= k) or (touch1 and t >= T - k):
                    continue
                gap = polygon_clearance(flat[i][1], Obstacle("", flat[j][1]))[0]
                if -gap > worst:
                    worst, what = -gap, f"held blocks {flat[i][0]} and {flat[j][0]} collide"
        others = [a for a in ("handL", "handR") if a not in moving]
        for a in others:
            p, rot = rob.hand_pose(Q[t], a)
            palms[a] = p - rot[:, 2] * probes[0][0]
        if len(palms) == 2:
            dist = float(np.linalg.norm(palms["handL"] - palms["handR"]))
            if st.separation - dist > max(worst, st.tolerance):
                worst, what = st.separation - dist, "the hands come too close"
    return worst, what


def _end_errors(spec, Q) -> tuple[float, list]:
    """True goal and waypoint errors of the moving arms, and their linearisations' targets."""
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    rob = robot()
    worst = 0.0
    terms = []
    for am in spec.arms:
        p_goal = hand_goal(am.goal_hand)[0]
        # The keyframe's own rotation: IK may have turned the symmetric hand half a revolution.
        q_goal = np.array(spec.q_start)
        q_goal[rob.arm_dofs(am.arm)] = am.goal
        r_goal = rob.hand_pose(q_goal, am.arm)[1]
        ks = _kinematics(Q[T], am.arm)
        e_end = np.concatenate([rotation_error(r_goal, ks.rot), p_goal - ks.p])
        worst = max(worst, float(np.linalg.norm(e_end[3:])), 0.1 * float(np.linalg.norm(e_end[:3])))
        dep = arr = None
        if am.depart is not None:
            p0 = rob.hand_pose(Q[0], am.arm)[0]
            target = p0 + np.array([am.depart[0], 0.0, am.depart[1]])
            kd = _kinematics(Q[k], am.arm)
            dep = (kd, target - kd.p)
            worst = max(worst, float(np.linalg.norm(target - kd.p)))
        if am.arrive is not None:
            target = p_goal + np.array([am.arrive[0], 0.0, am.arrive[1]])
            kr = _kinematics(Q[T - k], am.arm)
            arr = (kr, target - kr.p)
            worst = max(worst, float(np.linalg.norm(target - kr.p)))
        terms.append((ks, e_end, dep, arr))
    return worst, terms


#: Largest joint deviation (rad) from halfway between the waypoints that a via point's IK
#: solution may have, per initial guess: a guess on another IK branch would swing the wrist, but
#: in a cramped scene the branch a little farther away may be the one that clears the blocks.
_VIA_DEVIATIONS = (1.2, 1.6)


def _initial(spec: SegmentSpec, obstacles, max_deviation: float) -> np.ndarray:
    """Piecewise-linear joint path through IK solutions of the waypoints and a point above."""
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    rob = robot()
    Q = np.tile(np.array(spec.q_start), (T + 1, 1))
    tops = [float(ob.corners[:, 1].max()) for ob in obstacles if ob.corners is not None]
    for am in spec.arms:
        dofs = rob.arm_dofs(am.arm)
        start = np.array(am.start)
        goal = np.array(am.goal)
        start_hand = planar_hand(*rob.hand_pose(Q[0], am.arm))
        knots = {0: start, T: goal}
        dep = start_hand
        if am.depart is not None:
            dep = Pose(start_hand.x + am.depart[0], start_hand.z + am.depart[1], start_hand.angle)
            res = solve_ik(am.arm, *hand_goal(dep), seed=start)
            if res.ok:
                knots[k] = np.array(res.q)
        arr = am.goal_hand
        if am.arrive is not None:
            arr = Pose(arr.x + am.arrive[0], arr.z + am.arrive[1], arr.angle)
            res = solve_ik(am.arm, *hand_goal(arr), seed=goal)
            if res.ok:
                knots[T - k] = np.array(res.q)
        below = max(
            (-float(c[:, 1].min() - dep.z) for c in _held_corners(am, dep)),
            default=0.0,
        )
        z_via = max(dep.z, arr.z, max(tops, default=0.0) + below + 0.03)
        via = Pose((dep.x + arr.x) / 2, z_via, (dep.angle + arr.angle) / 2)
        # Seeded halfway between the waypoints' joints (and at them); a solution on another IK
        # branch would make the guess swing its wrist, so the one nearest halfway is kept.
        mid = (knots.get(k, start) + knots.get(T - k, goal)) / 2
        best = None
        for seed in (mid, knots.get(k, start), knots.get(T - k, goal)):
            res = solve_ik(am.arm, *hand_goal(via), seed=seed)
            dev = float(np.max(np.abs(np.array(res.q) - mid)))
            if res.ok and dev < max_deviation and (best is None or dev < best[0]):
                best = (dev, np.array(res.q))
        if best is not None:
            knots[T // 2] = best[1]
        ts = sorted(knots)
        for j in range(6):
            Q[:, dofs[j]] = np.interp(np.arange(T + 1), ts, [knots[t][j] for t in ts])
        fd = rob.finger_dofs[am.arm]
        for j in fd:
            Q[:, j] = np.linspace(am.fingers[0], am.fingers[1], T + 1)
    return Q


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
    windows = _contact_windows(spec, [*obstacles, TABLE_OBSTACLE])
    pairs = _pair_windows(spec)
    rows = sum(_rows_per_arm(len(am.held)) for am in spec.arms) + 4 * len(pairs) + 1
    prog = _program(
        len(spec.arms),
        rows,
        tuple(am.depart is not None for am in spec.arms),
        tuple(am.arrive is not None for am in spec.arms),
        st,
    )
    dofs = np.concatenate([rob.arm_dofs(am.arm) for am in spec.arms])
    prog.q0.value = np.array(spec.q_start)[dofs]
    prog.lo.value = rob.lower[dofs]
    prog.hi.value = rob.upper[dofs]
    # Each distinct initial guess in turn; the first guess's failure is the recorded reason.
    first, guesses = None, []
    for deviation in _VIA_DEVIATIONS:
        Q0 = _initial(spec, obstacles, deviation)
        if any(np.array_equal(Q0, g) for g in guesses):
            continue
        guesses.append(Q0)
        ok, reason, Q, it = _scp(spec, prog, Q0, dofs, obstacles, windows, pairs)
        if ok:
            return _segment(spec, Q, True, "", it, time.perf_counter() - t0)
        first = first or (reason, Q, it)
    reason, Q, it = first
    return _segment(spec, Q, False, reason, it, time.perf_counter() - t0)


def _scp(spec, prog, Qfull, dofs, obstacles, windows, pairs):
    """Sequential convex programming from the guess ``Qfull``: (ok, reason, Q, iterations)."""
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    rob = robot()
    rows = prog.h.shape[0] // (T - 1)
    reason = "not converged"
    for it in range(1, st.max_iterations + 1):
        err, terms = _end_errors(spec, Qfull)
        for a, (ks, e_end, dep, arr) in enumerate(terms):
            qa_T = Qfull[T][rob.arm_dofs(spec.arms[a].arm)]
            A = np.vstack([ks.ja, ks.jl])
            prog.end_A[a].value = A
            prog.end_c[a].value = A @ qa_T + e_end
            if dep is not None:
                kd, e = dep
                prog.dep_A[a].value = kd.jl
                prog.dep_c[a].value = kd.jl @ Qfull[k][rob.arm_dofs(spec.arms[a].arm)] + e
            if arr is not None:
                kr, e = arr
                prog.arr_A[a].value = kr.jl
                prog.arr_c[a].value = kr.jl @ Qfull[T - k][rob.arm_dofs(spec.arms[a].arm)] + e
        Gs, hs, Ps, ps = _assemble(spec, Qfull, obstacles, windows, pairs, rows)
        prog.G.value = np.vstack(Gs)
        prog.h.value = np.concatenate(hs)
        prog.P.value = np.vstack(Ps)
        prog.p.value = np.concatenate(ps)
        prog.qbar.value = Qfull[:, dofs]
        # A guess far from feasible (e.g. too fast for the velocity limits) may need a wider
        # trust region: widen it up to twice before giving up.
        for widen in range(3):
            prog.delta.value = st.trust_region * 3**widen
            status = prog.solve()
            if status in ("optimal", "optimal_inaccurate"):
                break
        if status not in ("optimal", "optimal_inaccurate"):
            reason = f"trajectory program {status} at iteration {it}"
            break
        Qfull = Qfull.copy()
        Qfull[:, dofs] = prog.Q.value
        err, _ = _end_errors(spec, Qfull)
        viol, what = _violations(spec, Qfull, obstacles, windows, pairs)
        if err < st.tolerance and viol < st.tolerance:
            return True, "", Qfull, it
        reason = f"not converged after {it} iterations: " + (
            f"end-effector error {err * 1000:.1f} mm" if err >= st.tolerance else what
        )
    return False, reason, Qfull, it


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


def hand_clearance_path(seg: Segment, arm: str) -> np.ndarray:
    """Palm centres (x, z) of an arm along a segment (for checks and drawings)."""
    f = robot().spec.finger[0]
    h = seg.hands[arm]
    return np.stack([h[:, 0] - f * np.sin(h[:, 2]), h[:, 1] + f * np.cos(h[:, 2])], axis=1)


__all__ = ["ArmMotion", "Segment", "SegmentSpec", "TrajectorySettings", "solve_segment"]
