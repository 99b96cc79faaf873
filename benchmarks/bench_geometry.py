"""Geometric solver benchmark: our SCP (cvxpy + Clarabel on DART) against rai's KOMO, per plan.

For the minimal one-hand and two-hand plans of the first problems of ``problems/paper.toml``:

* ours, cold: ``execute(plan)`` with the keyframe-IK and segment caches cleared (the cvxpy
  programs, built once per process and structure, are built before timing); also ms per
  keyframe (IK, grasp/placement search, effort) and per trajectory segment;
* KOMO: the same skeleton on a rai model of the same robot (same joints, link lengths, limits):
  at each timestamp the same grasp-centre pose as our keyframe (position and the approach and
  closing axes), ``stable`` mode switches for grasp and release, 20 slices per timestamp, order 2
  (squared accelerations), joint limits and collisions (blocks, table and palm spheres); timed
  from building the KOMO problem to the NLP solver's return.

Each plan is solved ``REPEATS`` times by each solver, taking turns, and the fastest run counts.

Run: ``python benchmarks/bench_geometry.py [N_PROBLEMS]`` (needs the ``bench`` extra: robotic,
and Debian's liblapack3). Prints one row per plan and the median ratio.
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np

from cogmodel.geometry import ARMS, execute, robot
from cogmodel.geometry import ik as ik_module
from cogmodel.geometry import trajectory as trajectory_module
from cogmodel.geometry.robot import ARM_JOINTS, arm_chain
from cogmodel.scene import load_problems
from cogmodel.symbolic.search import solve

#: Each plan is solved this many times by each solver and the fastest run is reported (the
#: machine may be shared; the minimum is the least disturbed measurement of either).
REPEATS = 5


def ours(plan, problem) -> tuple[float, float, int, int, object]:
    """Cold wall time (s), segment time (s), number of keyframes and of segments, the motion."""
    trajectory_module.solve_segment.cache_clear()
    ik_module._cached.cache_clear()
    t0 = time.perf_counter()
    m = execute(plan, problem)
    wall = time.perf_counter() - t0
    return wall, m.solve_seconds, len(plan.steps), len(m.configurations) or 1, m


def _quat_y(beta: float) -> list[float]:
    return [math.cos(beta / 2), 0.0, math.sin(beta / 2), 0.0]


def rai_config(problem):
    """The robot and the initial blocks as a rai Config (names as in cogmodel)."""
    import robotic as ry

    rob = robot()
    spec = rob.spec
    C = ry.Config()
    C.addFrame("table").setShape(ry.ST.box, [0.8, 0.4, 0.02]).setPosition([0, 0, -0.01]).setContact(
        1
    )
    torso = C.addFrame("torso").setPosition([0, spec.torso_y, 0])
    axes = {(0, 0, 1): ry.JT.hingeZ, (1, 0, 0): ry.JT.hingeX, (0, 1, 0): ry.JT.hingeY}
    for arm in ARMS:
        offsets, joint_axes = arm_chain(spec, arm)
        parent = torso.name
        dofs = rob.arm_dofs(arm)
        q0 = rob.home()
        for name, off, ax, d in zip(ARM_JOINTS, offsets, joint_axes, dofs, strict=True):
            pre = C.addFrame(f"{arm}_{name}_pre", parent).setRelativePosition(list(off))
            j = C.addFrame(f"{arm}_{name}", pre.name).setJoint(
                axes[ax], limits=[rob.lower[d], rob.upper[d]]
            )
            j.setJointState([q0[d]])
            parent = j.name
        # Grasp centre with the end-effector axes (z = approach, y = closing) as in robot.py.
        grip = C.addFrame(f"{arm}_grip", parent).setRelativePosition(list(rob.ee_offset))
        grip.setRelativeQuaternion(_rot_to_quat(np.array(robot_ee_rotation())))
        palm = C.addFrame(f"{arm}_palm", parent).setRelativePosition(list(rob.palm_offset))
        palm.setShape(ry.ST.sphere, [spec.palm_radius]).setContact(1)
    for b in problem.initial.blocks:
        # 2 mm smaller, as our contact tolerance: blocks resting on each other do not collide.
        size = [b.width - 0.004, b.depth, b.height - 0.004, 0.002]
        f = C.addFrame(b.name).setShape(ry.ST.ssBox, size)
        f.setPosition([b.pose.x, 0.0, b.pose.z]).setQuaternion(_quat_y(-b.pose.angle))
        f.setContact(1)
    return C


def robot_ee_rotation():
    from cogmodel.geometry.robot import _EE_ROTATION

    return _EE_ROTATION


def _rot_to_quat(r: np.ndarray) -> list[float]:
    w = math.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    return [w, x, y, z]


def komo(plan, problem, motion) -> tuple[float, bool, float]:
    """KOMO on the same skeleton, our keyframe hand poses as targets: (s, feasible, eq error)."""
    import robotic as ry

    rob = robot()
    t0 = time.perf_counter()
    C = rai_config(problem)
    K = ry.KOMO(C, plan.makespan, 20, 2, True)
    K.addControlObjective([], 2, 1.0)
    K.addObjective([], ry.FS.accumulatedCollisions, [], ry.OT.eq, [1e1])
    K.addObjective([], ry.FS.jointLimits, [], ry.OT.ineq, [1e1])
    steps = len(motion.trajectory) // max(plan.makespan, 1)
    for t in range(1, plan.makespan + 1):
        q = motion.trajectory[min(t * steps, len(motion.trajectory) - 1)]
        for m in plan.at(t):
            p, rot = rob.hand_pose(q, m.hand)
            grip = f"{m.hand}_grip"
            K.addObjective([t], ry.FS.position, [grip], ry.OT.eq, [1e2], list(p))
            K.addObjective([t], ry.FS.vectorZ, [grip], ry.OT.eq, [1e1], list(rot[:, 2]))
            K.addObjective([t], ry.FS.vectorY, [grip], ry.OT.eq, [1e1], list(rot[:, 1]))
            if m.kind == "grasp":
                K.addModeSwitch([t, -1.0], ry.SY.stable, [grip, m.obj])
            else:
                K.addModeSwitch([t, -1.0], ry.SY.stable, ["table", m.obj])
    ret = ry.NLP_Solver(K.nlp(), verbose=0).solve()
    seconds = time.perf_counter() - t0
    return seconds, bool(ret.feasible), float(ret.eq)


def main(n_problems: int = 6) -> None:
    problems = load_problems().problems[:n_problems]
    rows = []
    print(
        f"{'problem':>7} {'plan':>4} {'s':>2} {'ours ok':>7} {'ours ms':>8} {'seg ms':>7} "
        f"{'komo ok':>7} {'komo ms':>8} {'ratio':>6}"
    )
    keyframe_ms, segment_ms = [], []
    # Build the parametrised programs once (a per-process cost, like loading KOMO's library).
    for problem in problems:
        sols = solve(problem)
        for pool in (sols.one_hand, sols.two_hand):
            if pool:
                execute(min(pool, key=lambda p: (p.makespan, len(p.steps))), problem)
    for problem in problems:
        sols = solve(problem)
        for one in (True, False):
            pool = sols.one_hand if one else sols.two_hand
            if not pool:
                continue
            plan = min(pool, key=lambda p: (p.makespan, len(p.steps)))
            # The two solvers take turns, so that both see the same state of the machine.
            runs, komo_runs = [], []
            for _ in range(REPEATS):
                runs.append(ours(plan, problem))
                try:
                    komo_runs.append(komo(plan, problem, runs[-1][-1]))
                except Exception as exc:  # KOMO's failure is data for this row
                    print(f"  KOMO failed on problem {problem.id}: {exc}")
                    komo_runs.append((float("nan"), False, float("nan")))
            wall, seg, n_kf, n_seg, m = min(runs, key=lambda r: r[0])
            kt, kok, _ = min(komo_runs, key=lambda r: (r[0] != r[0], r[0]))  # NaN last
            keyframe_ms.append((wall - seg) / n_kf * 1000)
            segment_ms.append(seg / n_seg * 1000)
            ratio = wall / kt if kt == kt else float("nan")
            rows.append((problem.id, one, plan.makespan, m.feasible, wall, kt, kok, ratio))
            print(
                f"{problem.id:>7} {'one' if one else 'two':>4} {plan.makespan:>2} "
                f"{m.feasible!s:>7} {wall * 1000:8.0f} {seg / n_seg * 1000:7.0f} "
                f"{kok!s:>7} {kt * 1000:8.0f} {ratio:6.2f}"
            )
    ratios = [r[-1] for r in rows if r[-1] == r[-1]]
    feasible = sum(r[3] for r in rows), sum(r[6] for r in rows)
    print(f"plans: {len(rows)}; feasible: ours {feasible[0]}, KOMO {feasible[1]}")
    print(f"median ours/KOMO time ratio per plan: {statistics.median(ratios):.2f}")
    print(
        f"ours: median ms per plan {statistics.median(r[4] for r in rows) * 1000:.0f}, KOMO "
        f"{statistics.median(r[5] for r in rows) * 1000:.0f}"
    )
    print(
        f"ours: median ms per keyframe (IK, search, effort) {statistics.median(keyframe_ms):.1f}, "
        f"per trajectory segment {statistics.median(segment_ms):.1f}"
    )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 6)
