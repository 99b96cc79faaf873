"""The KOMO side of ``bench_geometry.py``: our plan's segment problems, stated to rai's KOMO.

For each timestamp of a plan our solver solves one segment (a :class:`SegmentSpec`: the moving
arms with their keyframes and waypoints, the blocks at rest, the blocks each hand carries, and
the blocks a move disturbs). KOMO gets the whole plan as one path over the same steps (one
phase per timestamp, ``settings.steps`` slices per phase, order 2: squared accelerations, as
ours) and, phase by phase, the same problem:

* the hand at our keyframe pose at the phase's end (position, approach and closing axes) and at
  our depart and arrive waypoints ``waypoint_steps`` slices from either end;
* an arm that does not move in our segment stays still (its joints' velocity zero);
* carried blocks as passengers: a ``stable`` mode switch attaches the grasped block to the
  grasp centre and every block riding on it (the blocks our grasp holds) to that block; a
  released block is attached to the table where KOMO put it;
* the same collision pairs with the same margins as our program: palm and wrist spheres of a
  moving hand against the blocks at rest (``clearance``) and above the table, its fingertips
  above the table, each carried block against the blocks at rest and the table (``tolerance``,
  exempt where ours is: while it lifts off or sets down), the two hands' loads against each
  other and each palm and wrist against the other hand's load, and the two palms
  ``separation`` apart; joint limits, and our velocity limits (each joint's change per step,
  which our ruler checks); a loaded hand's closing axis within our tilt bound of world y (its
  two off-plane components within ``out_of_plane / sqrt 2``);
* initialised like ours: with our SCP's first initial guess of each segment (piecewise linear
  in the joints through the IK solutions of the keyframes, the waypoints and a via point above
  the obstacles, with two loaded hands passing each other), computed outside KOMO's time. Ours
  goes on to further guesses when the first fails; KOMO gets the first only.

Both trajectories are judged by one ruler, :func:`judge`: our own end-error and violation check
(``end_errors`` and ``violations``, the test our SCP stops on), plus joint and velocity limits
and the idle arms' stillness, each within ``settings.tolerance`` (1 mm, 1 mrad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from cogmodel.geometry import ARMS, Motion, robot
from cogmodel.geometry.frames import hand_goal
from cogmodel.geometry.robot import _EE_ROTATION, ARM_JOINTS, arm_chain
from cogmodel.geometry.trajectory.arm_path import Iterate, end_errors
from cogmodel.geometry.trajectory.constraints import _exempt_near_touch, violations
from cogmodel.geometry.trajectory.contacts import collision_set
from cogmodel.geometry.trajectory.guesses import initial_guesses
from cogmodel.geometry.trajectory.program import max_steps
from cogmodel.geometry.trajectory.segment import SegmentSpec
from cogmodel.scene import Problem, relations
from cogmodel.symbolic.plan import Plan

#: Edge radius (m) of KOMO's blocks (sphere-swept boxes of our blocks' outer sizes). rai
#: measures how deep two boxes overlap only up to the sum of their radii (the swept spheres;
#: the cores' penetration is not computed), so a radius of 0.1 mm leaves KOMO blind to an
#: overlap deeper than 0.2 mm; 5 mm sees 10 mm, and rounds a corner by 2 mm on its diagonal.
#: A deeper overlap rai may even report as a separation (libccd's penetration fails on the
#: cores): on problem 1's two-hand plan it reads +10.7 mm where the two held blocks overlap by
#: 47 mm, and KOMO drifts into that overlap even when started from our feasible trajectory.
EDGE = 5e-3
#: How much nearer a rounded corner lets two blocks (or a block and the table) come than our
#: rectangles, at most (a corner against a face at 45 degrees): added to KOMO's margins there.
ROUNDING = EDGE * (math.sqrt(2) - 1)
#: Share of our tilt bound that KOMO's inequality gets: its solution meets inequalities only to
#: its stopping tolerance, and our check allows no excess tilt at all.
TILT_SHARE = 0.9
#: Scale of KOMO's collision inequalities (per metre).
COLLISION_SCALE = 1e1


@dataclass(frozen=True)
class Verdict:
    """One ruler's reading of a plan's trajectory: the worst error (m or rad) and where."""

    worst: float
    what: str
    feasible: bool


def joint_names(arm: str) -> list[str]:
    return [f"{arm}_{name}" for name in ARM_JOINTS]


def rai_config(problem: Problem):
    """The robot (same chain, limits and home pose as ours) and the initial blocks in rai."""
    import robotic as ry

    rob = robot()
    spec = rob.spec
    C = ry.Config()
    table = C.addFrame("table").setShape(ry.ST.ssBox, [4.0, 1.0, 0.2, 0.01])
    table.setPosition([0, 0, -0.1])
    table.setContact(1)
    torso = C.addFrame("torso").setPosition([0, spec.torso_y, 0])
    axes = {(0, 0, 1): ry.JT.hingeZ, (1, 0, 0): ry.JT.hingeX, (0, 1, 0): ry.JT.hingeY}
    home = rob.home()
    for arm in ARMS:
        offsets, joint_axes = arm_chain(spec, arm)
        parent = torso.name
        for name, off, ax, d in zip(
            joint_names(arm), offsets, joint_axes, rob.arm_dofs(arm), strict=True
        ):
            pre = C.addFrame(f"{name}_pre", parent).setRelativePosition(list(off))
            joint = C.addFrame(name, pre.name).setJoint(
                axes[ax], limits=[rob.lower[d], rob.upper[d]]
            )
            joint.setJointState([home[d]])
            parent = joint.name
        # Grasp centre with the end-effector axes (z = approach, y = closing) as in robot.py;
        # the palm and wrist spheres where our probes are (the wrist at the hand body's origin).
        grip = C.addFrame(f"{arm}_grip", parent).setRelativePosition(list(rob.ee_offset))
        grip.setRelativeQuaternion(_rot_to_quat(_EE_ROTATION))
        palm = C.addFrame(f"{arm}_palm", parent).setRelativePosition(list(rob.palm_offset))
        palm.setShape(ry.ST.sphere, [spec.palm_radius]).setContact(1)
        C.addFrame(f"{arm}_wrist", parent).setShape(ry.ST.sphere, [spec.wrist_radius]).setContact(1)
    for b in problem.initial.blocks:
        f = C.addFrame(b.name).setShape(ry.ST.ssBox, [b.width, b.depth, b.height, EDGE])
        f.setPosition([b.pose.x, 0.0, b.pose.z]).setQuaternion(_quat_y(-b.pose.angle))
        f.setContact(1)
    return C


def _quat_y(beta: float) -> list[float]:
    return [math.cos(beta / 2), 0.0, math.sin(beta / 2), 0.0]


def _rot_to_quat(r: np.ndarray) -> list[float]:
    w = math.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    return [w, x, y, z]


def _runs(steps: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous runs (first, last) of the sorted steps."""
    out: list[tuple[int, int]] = []
    for s in steps.tolist():
        if out and s == out[-1][1] + 1:
            out[-1] = (out[-1][0], s)
        else:
            out.append((s, s))
    return out


class _Phase:
    """Adds one phase's objectives, KOMO times being ``phase`` + step / T."""

    def __init__(self, K, phase: int, spec: SegmentSpec) -> None:
        self.K, self.phase, self.T = K, phase, spec.settings.steps

    def time(self, step: int) -> float:
        return self.phase + step / self.T

    def over(self, steps, feature, frames, kind, scale, target, order: int = -1) -> None:
        """The objective at each of ``steps`` (array of steps 1..T), in contiguous runs."""
        for a, b in _runs(np.asarray(steps)):
            self.K.addObjective(
                [self.time(a), self.time(b)], feature, frames, kind, scale, target, order
            )


def komo_problem(
    C, problem: Problem, plan: Plan, motion: Motion, specs: list[SegmentSpec], init: np.ndarray
):
    """The KOMO problem of the plan (see the module docstring), initialised with ``init`` (our
    joint order, see :func:`first_guesses`); not yet solved."""
    import robotic as ry

    rob = robot()
    st = specs[0].settings
    T, k = st.steps, st.waypoint_steps
    K = ry.KOMO(C, plan.makespan, T, 2, False)
    K.addControlObjective([], 2, 1.0)
    K.addObjective([], ry.FS.jointLimits, [], ry.OT.ineq, [1e1])
    scenes = [problem.initial, *motion.configurations]
    held_before: frozenset[str] = frozenset()
    inner = np.arange(1, T)
    tilt = TILT_SHARE * st.out_of_plane / math.sqrt(2)
    for t, spec in enumerate(specs, start=1):
        ph = _Phase(K, t - 1, spec)
        moving = {am.arm: am for am in spec.arms}
        collisions, _ = collision_set(spec)
        names = [ob.name for ob in collisions.obstacles]
        q_start = np.array(spec.q_start)
        for arm in ARMS:
            if arm not in moving:
                K.addObjective(
                    [ph.time(1), ph.time(T)],
                    ry.FS.qItself,
                    joint_names(arm),
                    ry.OT.eq,
                    [1e1],
                    [],
                    1,
                )
        vstep = max_steps(len(spec.arms), st)
        for a, am in enumerate(spec.arms):
            grip, probes = f"{am.arm}_grip", (f"{am.arm}_palm", f"{am.arm}_wrist")
            # Our velocity limits, per step: KOMO's order-1 feature is the change over a slice
            # divided by the slice's duration, 1 / T of a phase.
            limit = list(vstep[6 * a : 6 * a + 6] * T)
            for sign in (1.0, -1.0):
                K.addObjective(
                    [ph.time(1), ph.time(T)],
                    ry.FS.qItself,
                    joint_names(am.arm),
                    ry.OT.ineq,
                    list(sign * np.eye(6)),
                    [sign * v for v in limit],
                    1,
                )
            q_goal = q_start.copy()
            q_goal[rob.arm_dofs(am.arm)] = am.goal
            p_goal = hand_goal(am.goal_hand)[0]
            r_goal = rob.hand_pose(q_goal, am.arm)[1]
            K.addObjective([ph.time(T)], ry.FS.position, [grip], ry.OT.eq, [1e2], list(p_goal))
            K.addObjective([ph.time(T)], ry.FS.vectorZ, [grip], ry.OT.eq, [1e1], list(r_goal[:, 2]))
            K.addObjective([ph.time(T)], ry.FS.vectorY, [grip], ry.OT.eq, [1e1], list(r_goal[:, 1]))
            if am.depart is not None:
                p0 = rob.hand_pose(q_start, am.arm)[0]
                target = p0 + np.array([am.depart[0], 0.0, am.depart[1]])
                K.addObjective([ph.time(k)], ry.FS.position, [grip], ry.OT.eq, [1e2], list(target))
            if am.arrive is not None:
                target = p_goal + np.array([am.arrive[0], 0.0, am.arrive[1]])
                K.addObjective(
                    [ph.time(T - k)], ry.FS.position, [grip], ry.OT.eq, [1e2], list(target)
                )
            ph.over(inner, ry.FS.position, [grip], ry.OT.ineq, [[0.0, 0.0, -1.0]], [0.0, 0.0, 0.0])
            for probe in probes:
                ph.over(
                    inner, ry.FS.negDistance, [probe, "table"], ry.OT.ineq, [COLLISION_SCALE], [0.0]
                )
                for name in names:
                    ph.over(
                        inner,
                        ry.FS.negDistance,
                        [probe, name],
                        ry.OT.ineq,
                        [COLLISION_SCALE],
                        [-st.clearance],
                    )
            for b, (block, _) in enumerate(am.held):
                skip = collisions.skips[a][b]
                for j, name in enumerate([*names, "table"]):
                    steps = inner[~skip[inner, j]]
                    ph.over(
                        steps,
                        ry.FS.negDistance,
                        [block.name, name],
                        ry.OT.ineq,
                        [COLLISION_SCALE],
                        [-st.tolerance - ROUNDING],
                    )
            if am.held:
                ph.over(
                    inner,
                    ry.FS.vectorY,
                    [grip],
                    ry.OT.ineq,
                    [[1, 0, 0], [0, 0, 1]],
                    [tilt, 0, tilt],
                )
                ph.over(
                    inner,
                    ry.FS.vectorY,
                    [grip],
                    ry.OT.ineq,
                    [[-1, 0, 0], [0, 0, -1]],
                    [-tilt, 0, -tilt],
                )
        flat = [block.name for am in spec.arms for block, _ in am.held]
        for key, touch in collisions.pairs.items():
            steps = inner[~_exempt_near_touch(touch, inner, st)]
            pair = [flat[key[0]], flat[key[1]]]
            ph.over(
                steps,
                ry.FS.negDistance,
                pair,
                ry.OT.ineq,
                [COLLISION_SCALE],
                [-st.tolerance - ROUNDING],
            )
        for (a, i, b, j), touch in collisions.cross.items():
            steps = inner[~_exempt_near_touch(touch, inner, st)]
            probe = f"{spec.arms[a].arm}_{'palm' if i == 0 else 'wrist'}"
            pair = [probe, spec.arms[b].held[j][0].name]
            ph.over(steps, ry.FS.negDistance, pair, ry.OT.ineq, [COLLISION_SCALE], [-st.clearance])
        room = st.separation - 2 * rob.spec.palm_radius
        palms = [f"{arm}_palm" for arm in ARMS]
        ph.over(inner, ry.FS.negDistance, palms, ry.OT.ineq, [COLLISION_SCALE], [-room])
        # Mode switches at the phase's end: grasps attach the block and its riders.
        held_after = motion.held[t - 1]
        rel = relations(scenes[t - 1])
        for m in plan.at(t):
            if m.kind == "grasp":
                K.addModeSwitch([t, -1.0], ry.SY.stable, [f"{m.hand}_grip", m.obj])
                grasped = {g.obj for g in plan.at(t) if g.kind == "grasp"}
                for rider in _riders(rel, m.obj, held_after - held_before - grasped):
                    K.addModeSwitch([t, -1.0], ry.SY.stable, [m.obj, rider])
            else:
                K.addModeSwitch([t, -1.0], ry.SY.stable, ["table", m.obj])
        held_before = held_after
    K.initWithPath(init[1:, _komo_dofs(C)])
    return K


def _riders(rel, obj: str, newly_held: frozenset[str]) -> list[str]:
    """The newly held blocks resting on ``obj`` (directly or on each other), bottom first."""
    out, todo = [], [obj]
    while todo:
        for above in rel.supported_by(todo.pop(0)):
            if above in newly_held and above not in out and above != obj:
                out.append(above)
                todo.append(above)
    return out


def first_guesses(specs: list[SegmentSpec]) -> np.ndarray:
    """(makespan * T + 1, 16): our SCP's first initial guess of each segment, end to end."""
    parts = [np.array(specs[0].q_start)[None]]
    for spec in specs:
        parts.append(next(initial_guesses(spec, collision_set(spec)[0]))[1:])
    return np.concatenate(parts)


def _komo_dofs(C) -> np.ndarray:
    """Our joint index of each of KOMO's joints, in KOMO's order."""
    rob = robot()
    ours = {
        n: int(d) for arm in ARMS for n, d in zip(joint_names(arm), rob.arm_dofs(arm), strict=True)
    }
    return np.array([ours[n] for n in C.getJointNames()])


def komo_trajectory(C, K, motion: Motion) -> np.ndarray:
    """KOMO's path as our (makespan * T + 1, 16) trajectory (fingers as ours: KOMO has none)."""
    Q = np.array(motion.trajectory, dtype=float)
    Q[1:, _komo_dofs(C)] = K.getPath()
    return Q


def judge(Q: np.ndarray, specs: list[SegmentSpec]) -> Verdict:
    """Our check of a plan's trajectory ``Q`` (makespan * T + 1, 16), segment by segment: the
    end and waypoint errors and the constraint violations our SCP stops on, joint limits,
    velocity limits (their relative excess) and the idle arms' stillness (rad)."""
    rob = robot()
    worst, what = 0.0, ""
    tol = specs[0].settings.tolerance
    for t, spec in enumerate(specs):
        T = spec.settings.steps
        seg = Q[t * T : (t + 1) * T + 1]
        spec = replace(spec, q_start=tuple(float(v) for v in seg[0]))
        collisions, overlap = collision_set(spec)
        if overlap:
            return Verdict(math.inf, f"t={t + 1}: {overlap}", False)
        it = Iterate(spec, seg, collisions.obstacles)
        err = end_errors(spec, it.arms)[0]
        viol, why = violations(spec, it, collisions)
        moving = np.concatenate([rob.arm_dofs(am.arm) for am in spec.arms])
        idle = np.setdiff1d(np.concatenate([rob.arm_dofs(a) for a in ARMS]), moving)
        limits = max(
            float(np.max(rob.lower[moving] - seg[:, moving])),
            float(np.max(seg[:, moving] - rob.upper[moving])),
        )
        speed = np.abs(np.diff(seg[:, moving], axis=0)) / max_steps(len(spec.arms), spec.settings)
        drift = float(np.max(np.abs(seg[:, idle] - seg[0, idle]))) if len(idle) else 0.0
        excess = float(speed.max()) - 1.0
        for value, label in (
            (err, f"end-effector or waypoint error {err * 1000:.1f} mm"),
            (viol, f"{why} {viol * 1000:.1f} (mm, mrad)"),
            (limits, f"joint limit exceeded by {limits * 1000:.1f} mrad"),
            (excess, f"velocity limit exceeded by {excess * 100:.0f} %"),
            (drift, f"an idle arm moves {drift * 1000:.1f} mrad"),
        ):
            if value > worst:
                worst, what = value, f"t={t + 1}: {label}"
    return Verdict(worst, what, worst <= tol)
