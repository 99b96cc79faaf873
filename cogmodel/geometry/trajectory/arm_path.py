"""Kinematics of a trajectory iterate from DART: the moving arms' grasp centres, palm and
wrist probes and held-block corners with their Jacobians, their clearances to the obstacles,
and the errors of the end conditions (goal and waypoints)."""

from __future__ import annotations

import numpy as np

from cogmodel.geometry.collision import Obstacle, point_clearances, polygon_clearances
from cogmodel.geometry.frames import compose, hand_goal
from cogmodel.geometry.ik import rotation_error
from cogmodel.geometry.robot import ARMS, robot
from cogmodel.geometry.trajectory.segment import ArmMotion, SegmentSpec
from cogmodel.scene import Pose

#: Metres that a radian of the goal's rotation error counts as in the worst end error (which is
#: held to the tolerance: 10 mrad count as 1 mm).
_ROTATION_LEVER = 0.1


def skew(r: np.ndarray) -> np.ndarray:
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


def probe_offsets() -> tuple[tuple[float, float], ...]:
    """Palm and wrist: (distance behind the grasp centre along the approach axis, radius)."""
    s = robot().spec
    return ((s.finger[0], s.palm_radius), (s.finger[0] + s.hand[0], s.wrist_radius))


def held_corners(am: ArmMotion, hand: Pose) -> list[np.ndarray]:
    return [block.moved(compose(hand, rel)).corners() for block, rel in am.held]


#: (arm, probe, other arm, its held block): a palm or wrist and a block the other hand holds.
CrossKey = tuple[int, int, int, int]


class ArmPath:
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
        self.p, self.rot, self.ja, self.jl = rob.kinematics_along(Q, am.arm)
        approach = self.rot[:, :, 2]
        self.hand = np.stack(
            [self.p[:, 0], self.p[:, 2], np.arctan2(approach[:, 0], -approach[:, 2])], axis=1
        )
        backs = np.array([back for back, _ in probe_offsets()])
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
        return self.jl[steps, None] - np.einsum("tkij,tjc->tkic", skew(r), self.ja[steps])


class Iterate:
    """Kinematics and clearances of one trajectory iterate, computed once: the linearisation
    around it, its constraint violations and its end-effector errors all read them."""

    def __init__(self, spec: SegmentSpec, Q: np.ndarray, obstacles: list[Obstacle]) -> None:
        self.Q = Q
        self.rects = np.array([ob.corners for ob in obstacles]).reshape(-1, 4, 2)
        self.arms = [ArmPath(am, Q) for am in spec.arms]
        m = len(self.rects)
        radii = np.array([radius for _, radius in probe_offsets()])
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
                self.idle_palms.append(p - rot[:, 2] * probe_offsets()[0][0])

    @classmethod
    def kinematics(cls, spec: SegmentSpec, Q: np.ndarray) -> Iterate:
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
        radius = probe_offsets()[i][1]
        gap, normal = point_clearances(centres, np.full(len(centres), radius), rects)
        return gap, normal, centres - normal * (gap + radius)[:, None]


def end_errors(spec, paths) -> tuple[float, list]:
    """True goal and waypoint errors of the moving arms, and their linearisations' targets:
    per arm (goal error (6,), depart error (3,) or None, arrive error (3,) or None).

    ``paths``: per moving arm, its grasp centres ``p`` and rotations ``rot`` by step (an
    :class:`ArmPath`, or :class:`EndPoses` where only the start, waypoints and end count)."""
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
        worst = max(
            worst,
            float(np.linalg.norm(e_end[3:])),
            _ROTATION_LEVER * float(np.linalg.norm(e_end[:3])),
        )
        dep = arr = None
        if am.depart is not None:
            dep = path.p[0] + np.array([am.depart[0], 0.0, am.depart[1]]) - path.p[k]
            worst = max(worst, float(np.linalg.norm(dep)))
        if am.arrive is not None:
            arr = p_goal + np.array([am.arrive[0], 0.0, am.arrive[1]]) - path.p[T - k]
            worst = max(worst, float(np.linalg.norm(arr)))
        terms.append((e_end, dep, arr))
    return worst, terms


class EndPoses:
    """Grasp centres, rotations and Jacobians of one arm at the steps its end conditions name
    (start, waypoints, end); the other steps stay zero. A few DART queries, not T + 1."""

    def __init__(self, am: ArmMotion, Q: np.ndarray, steps: tuple[int, ...]) -> None:
        rob = robot()
        self.p = np.zeros((len(Q), 3))
        self.rot = np.zeros((len(Q), 3, 3))
        self.ja = np.zeros((len(Q), 3, 6))
        self.jl = np.zeros((len(Q), 3, 6))
        at = list(steps)
        self.p[at], self.rot[at], self.ja[at], self.jl[at] = rob.kinematics_along(Q[at], am.arm)
