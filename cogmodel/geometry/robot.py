"""The two-arm robot as a DART skeleton, with the kinematic and dynamic queries the solver needs.

World frame (metres): ``x`` along the table as in the scene (0 = middle spot, + to the camera's
right), ``y`` depth away from the camera (the blocks stand in the plane y = 0), ``z`` up from the
table surface. The robot faces the camera from behind the table, so its left arm (``handL``) is
on the +x side and its right arm (``handR``) on the -x side, as in the paper's Figure 3.

Per arm, 8 DOF (16 in all):

====================  ====  ================================================  ===============
joint                 DOF   axis (zero pose: arm horizontal, pointing at -y)   limits (rad, m)
====================  ====  ================================================  ===============
shoulder yaw, pitch   2     world z, then the arm's horizontal x              see ARM_LIMITS
elbow flex, roll      2     x, then the forearm's long axis (pronation)
wrist pitch, roll     2     x, then the hand's long axis
fingers               2     prismatic, each finger along the closing axis     0 .. 0.04 m
====================  ====  ================================================  ===============

The paper's robot had 12 DOF (2 per shoulder, wrist and hand). We add a 2-DOF elbow because the
grasp below fixes all six coordinates of the hand: with a 4-DOF arm the hand could not reach a
point at a chosen distance while holding a chosen orientation.

Grasp convention: the fingers close along world y on a block's front and back faces, so they
straddle the image plane and never touch the neighbouring blocks in it; the hand approaches in the
x-z plane. The end-effector frame sits at the grasp centre, between the fingertips: its z axis is
the approach direction (palm -> fingertips), its y axis the closing axis.

Dimensions and masses (human-like, documented for the effort figures): upper arm 0.34 m, 2.0 kg;
forearm 0.34 m, 1.3 kg; hand (wrist -> palm) 0.06 m, 0.4 kg; fingers 0.085 m, 0.05 kg each; the
torso is fixed and does not move. Velocity limit 5 rad/s for every arm joint, 0.2 m/s for fingers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import dartpy as dart
import numpy as np

from cogmodel.symbolic.names import HANDS

#: The arms, named as the planner names its hands (left first).
ARMS: tuple[str, ...] = HANDS
LEFT = HANDS[0]
ARM_JOINTS: tuple[str, ...] = (
    "shoulder_yaw",
    "shoulder_pitch",
    "elbow_flex",
    "elbow_roll",
    "wrist_pitch",
    "wrist_roll",
)
#: Position limits (rad) of the six arm joints, the same for both arms (yaw mirrored for handR).
ARM_LIMITS: tuple[tuple[float, float], ...] = (
    (-1.7, 1.7),
    (-1.5, 2.0),
    (-2.6, 2.6),
    (-3.1, 3.1),
    (-2.4, 2.4),
    (-3.1, 3.1),
)
ARM_VELOCITY = 5.0  # rad/s
FINGER_OPEN = 0.04  # m, each finger's travel from the closing axis
FINGER_VELOCITY = 0.2  # m/s


@dataclass(frozen=True)
class RobotSpec:
    """Dimensions (m) and masses (kg) of the robot; the defaults are documented above."""

    torso_y: float = 0.36
    shoulder_z: float = 0.42
    shoulder_half_width: float = 0.17
    upper_arm: tuple[float, float] = (0.34, 2.0)
    forearm: tuple[float, float] = (0.34, 1.3)
    hand: tuple[float, float] = (0.06, 0.4)
    finger: tuple[float, float] = (0.085, 0.05)
    #: Radii of the spheres standing for the palm and the wrist in collision checks.
    palm_radius: float = 0.02
    wrist_radius: float = 0.025


def _iso(translation=(0.0, 0.0, 0.0), rotation: np.ndarray | None = None) -> dart.math.Isometry3:
    t = dart.math.Isometry3()
    t.set_identity()
    t.set_translation(np.asarray(translation, dtype=float))
    if rotation is not None:
        t.set_rotation(np.asarray(rotation, dtype=float))
    return t


def _box_body(body: dart.dynamics.BodyNode, size, mass: float, offset) -> None:
    """Give a body a box shape and the inertia of a solid box of that size and mass."""
    shape = dart.dynamics.BoxShape(np.asarray(size, dtype=float))
    node = body.createShapeNode(shape)
    node.setRelativeTransform(_iso(offset))
    node.createVisualAspect()
    inertia = dart.dynamics.Inertia()
    inertia.setMass(mass)
    inertia.setLocalCOM(np.asarray(offset, dtype=float))
    inertia.setMoment(shape.computeInertia(mass))
    body.setInertia(inertia)


#: For a rotation about coordinate axis k, the two columns it mixes (u -> v is the positive turn).
_OTHER_AXES = {0: (1, 2), 1: (2, 0), 2: (0, 1)}

#: End-effector frame in the hand body: z = approach (-y in the zero pose), y = closing (+x).
_EE_ROTATION = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
#: Its columns as (column of the hand body's rotation, sign).
_EE_COLUMNS = tuple(
    (int(np.flatnonzero(col)[0]), float(col[np.flatnonzero(col)[0]])) for col in _EE_ROTATION.T
)


def _along(cols: list[np.ndarray], offset: np.ndarray) -> np.ndarray:
    """``rotation @ offset`` for a stack of rotations given by their columns (S, 3) each."""
    return cols[0] * offset[0] + cols[1] * offset[1] + cols[2] * offset[2]


def arm_chain(
    spec: RobotSpec, arm: str
) -> tuple[list[tuple[float, float, float]], list[tuple[int, int, int]]]:
    """The arm's kinematic chain: each joint's offset from its parent and its axis, in
    :data:`ARM_JOINTS` order (also what the KOMO benchmark rebuilds the same robot from)."""
    side = 1.0 if arm == LEFT else -1.0
    offsets = [
        (side * spec.shoulder_half_width, 0.0, spec.shoulder_z),
        (0.0, 0.0, 0.0),
        (0.0, -spec.upper_arm[0], 0.0),
        (0.0, 0.0, 0.0),
        (0.0, -spec.forearm[0], 0.0),
        (0.0, 0.0, 0.0),
    ]
    axes = [(0, 0, 1), (1, 0, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0)]
    return offsets, axes


class Robot:
    """The DART skeleton and the queries on it. One per process (see :func:`robot`).

    Joint vectors ``q`` are the skeleton's 16 positions: for each arm in :data:`ARMS` its six
    :data:`ARM_JOINTS` then its two fingers. :meth:`arm_dofs` gives an arm's six indices.
    """

    def __init__(self, spec: RobotSpec = RobotSpec()) -> None:
        self.spec = spec
        skel = dart.dynamics.Skeleton("robot")
        self.skeleton = skel
        torso_joint, torso = skel.createWeldJointAndBodyNodePair()
        torso_joint.setTransformFromParentBodyNode(_iso((0.0, spec.torso_y, 0.0)))
        torso.setName("torso")
        _box_body(torso, (0.3, 0.2, 0.5), 20.0, (0.0, 0.1, spec.shoulder_z - 0.1))
        self.ee: dict[str, dart.dynamics.BodyNode] = {}
        self.wrist: dict[str, dart.dynamics.BodyNode] = {}
        self.ee_offset = np.array([0.0, -(spec.hand[0] + spec.finger[0]), 0.0])
        self.palm_offset = np.array([0.0, -spec.hand[0], 0.0])
        self._dofs: dict[str, np.ndarray] = {}
        for arm in ARMS:
            side = 1.0 if arm == LEFT else -1.0
            parent = torso
            offsets, axes = arm_chain(spec, arm)
            links = [
                None,
                (spec.upper_arm, (0.06, 0.06)),
                None,
                (spec.forearm, (0.05, 0.05)),
                None,
                (spec.hand, (0.08, 0.03)),
            ]
            for name, offset, axis, link, (lo, hi) in zip(
                ARM_JOINTS, offsets, axes, links, ARM_LIMITS, strict=True
            ):
                if name == "shoulder_yaw" and side < 0:
                    lo, hi = -hi, -lo
                props = dart.dynamics.RevoluteJointProperties()
                props.mName = f"{arm}_{name}"
                props.mAxis = np.array(axis, dtype=float)
                props.mT_ParentBodyToJoint = _iso(offset)
                joint, body = skel.createRevoluteJointAndBodyNodePair(parent, props)
                joint.setPositionLowerLimit(0, lo)
                joint.setPositionUpperLimit(0, hi)
                joint.setVelocityLowerLimit(0, -ARM_VELOCITY)
                joint.setVelocityUpperLimit(0, ARM_VELOCITY)
                body.setName(f"{arm}_{name}_link")
                if link is None:
                    _box_body(body, (0.02, 0.02, 0.02), 0.01, (0.0, 0.0, 0.0))
                else:
                    (length, mass), (sx, sz) = link
                    _box_body(body, (sx, length, sz), mass, (0.0, -length / 2, 0.0))
                parent = body
            self.wrist[arm] = parent
            self.ee[arm] = parent
            for k, sign in enumerate((1.0, -1.0)):
                props = dart.dynamics.PrismaticJointProperties()
                props.mName = f"{arm}_finger{k}"
                props.mAxis = np.array((sign, 0.0, 0.0))
                props.mT_ParentBodyToJoint = _iso((0.0, -spec.hand[0], 0.0))
                joint, body = skel.createPrismaticJointAndBodyNodePair(parent, props)
                joint.setPositionLowerLimit(0, 0.0)
                joint.setPositionUpperLimit(0, FINGER_OPEN)
                joint.setVelocityLowerLimit(0, -FINGER_VELOCITY)
                joint.setVelocityUpperLimit(0, FINGER_VELOCITY)
                body.setName(f"{arm}_finger{k}_link")
                length, mass = spec.finger
                _box_body(body, (0.01, length, 0.02), mass, (0.0, -length / 2, 0.0))
            self._dofs[arm] = np.array(
                [skel.getDof(f"{arm}_{name}").getIndexInSkeleton() for name in ARM_JOINTS]
            )
        self.n = skel.getNumDofs()
        self.lower = np.array(skel.getPositionLowerLimits())
        self.upper = np.array(skel.getPositionUpperLimits())
        self.velocity = np.array(skel.getVelocityUpperLimits())
        self.finger_dofs = {
            arm: np.array([skel.getDof(f"{arm}_finger{k}").getIndexInSkeleton() for k in (0, 1)])
            for arm in ARMS
        }
        self._q: bytes | None = None  # the positions last set, as bytes (cheap to compare)
        #: Per arm, its joints' offsets (6, 3) and axes (the index of the coordinate axis).
        self._chains = {
            arm: (np.array(offsets), tuple(int(np.argmax(axis)) for axis in axes))
            for arm in ARMS
            for offsets, axes in [arm_chain(spec, arm)]
        }

    def arm_dofs(self, arm: str) -> np.ndarray:
        return self._dofs[arm]

    def set(self, q: np.ndarray) -> None:
        """Set the skeleton's positions (skipped when unchanged: DART recomputes lazily anyway)."""
        key = np.asarray(q, dtype=float).tobytes()
        if key != self._q:
            self.skeleton.setPositions(q)
            self._q = key

    def hand_pose(self, q: np.ndarray, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """World position of the grasp centre and world rotation of the end-effector frame."""
        self.set(q)
        t = self.ee[arm].getWorldTransform()
        rot = t.rotation()
        return rot @ self.ee_offset + t.translation(), rot @ _EE_ROTATION

    def point(self, q: np.ndarray, arm: str, local: np.ndarray) -> np.ndarray:
        """World position of a point given in the end-effector frame."""
        self.set(q)
        t = self.ee[arm].getWorldTransform()
        return t.rotation() @ (self.ee_offset + _EE_ROTATION @ local) + t.translation()

    def arm_points(self, q: np.ndarray, arm: str) -> np.ndarray:
        """World positions (5, 3) of shoulder, elbow, wrist, palm and grasp centre (drawings)."""
        self.set(q)
        elbow = self.skeleton.getBodyNode(f"{arm}_elbow_flex_link").getWorldTransform()
        shoulder = self.skeleton.getBodyNode(f"{arm}_shoulder_yaw_link").getWorldTransform()
        wrist = self.ee[arm].getWorldTransform()
        palm = wrist.rotation() @ self.palm_offset + wrist.translation()
        grasp = wrist.rotation() @ self.ee_offset + wrist.translation()
        return np.array(
            [shoulder.translation(), elbow.translation(), wrist.translation(), palm, grasp]
        )

    def kinematics(
        self, q: np.ndarray, arm: str
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`hand_pose` and the grasp centre's world Jacobians in one query: (position,
        rotation, angular (3 x 6), linear (3 x 6)). DART gives the hand body's world Jacobian at
        an offset; the six columns are the arm's own joints (the torso is welded)."""
        self.set(q)
        t = self.ee[arm].getWorldTransform()
        rot = t.rotation()
        j = self.skeleton.getWorldJacobian(self.ee[arm], self.ee_offset)[:, self._dofs[arm]]
        return rot @ self.ee_offset + t.translation(), rot @ _EE_ROTATION, j[:3], j[3:]

    def kinematics_along(
        self, Q: np.ndarray, arm: str
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`kinematics` at every row of ``Q`` (S, 16) at once: (S, 3), (S, 3, 3),
        (S, 3, 6), (S, 3, 6). A trajectory iterate needs all T + 1 steps, and a DART query per
        step (30-60 us of binding overhead each) cost more than the arithmetic: this composes
        the same chain (:func:`arm_chain`, the joints DART was built from; the torso is welded
        without a rotation) in numpy, within 1e-14 of DART (a test compares them). Elementwise
        arithmetic and ``math.cos`` only, no matrix products: numpy's go through BLAS, whose
        kernels round differently on different CPUs."""
        offsets, axes = self._chains[arm]
        qa = np.asarray(Q, dtype=float)[:, self._dofs[arm]]
        steps = len(qa)
        angles = qa.ravel().tolist()
        cos = np.array([math.cos(a) for a in angles]).reshape(qa.shape)
        sin = np.array([math.sin(a) for a in angles]).reshape(qa.shape)
        # Columns of the running rotation (each (S, 3)) and the running origin.
        cols = [np.zeros((steps, 3)) for _ in range(3)]
        for k in range(3):
            cols[k][:, k] = 1.0
        origin = np.zeros((steps, 3))
        origin[:, 1] = self.spec.torso_y
        origins = np.empty((steps, 3, 6))
        jac_angular = np.empty((steps, 3, 6))
        for j, (offset, axis) in enumerate(zip(offsets, axes, strict=True)):
            origin = origin + _along(cols, offset)
            origins[:, :, j] = origin
            jac_angular[:, :, j] = cols[axis]  # the joint's world axis
            # Post-multiplying by a rotation about a coordinate axis mixes the other two columns.
            u, v = _OTHER_AXES[axis]
            c, s = cos[:, j, None], sin[:, j, None]
            cols[u], cols[v] = c * cols[u] + s * cols[v], c * cols[v] - s * cols[u]
        p = origin + _along(cols, self.ee_offset)
        r = p[:, :, None] - origins  # (S, 3, 6): from each joint to the grasp centre
        w = jac_angular
        jac_linear = np.stack(
            [
                w[:, 1] * r[:, 2] - w[:, 2] * r[:, 1],
                w[:, 2] * r[:, 0] - w[:, 0] * r[:, 2],
                w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0],
            ],
            axis=1,
        )
        # The end-effector frame's columns are signed columns of the hand body's (exactly).
        ee = np.stack([sign * cols[k] for k, sign in _EE_COLUMNS], axis=2)
        return p, ee, jac_angular, jac_linear

    def home(self) -> np.ndarray:
        """A relaxed posture: hands open, pointing down 0.28 m above x = +-0.22 in the plane y = 0.

        (The angles are the IK solution for that hand pose, rounded.)
        """
        q = np.zeros(self.n)
        for arm in ARMS:
            side = 1.0 if arm == LEFT else -1.0
            q[self._dofs[arm]] = (side * 0.1379, -1.0206, 2.0137, 0.0, 0.5777, side * 1.4334)
            q[self.finger_dofs[arm]] = FINGER_OPEN
        return q

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        self.set(q)
        return np.array(self.skeleton.getMassMatrix())

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Joint torques (N m, N for fingers) that produce ``ddq`` at (q, dq) under gravity."""
        self.set(q)
        self.skeleton.setVelocities(dq)
        self.skeleton.setAccelerations(ddq)
        self.skeleton.computeInverseDynamics()
        tau = np.array(self.skeleton.getForces())
        self.skeleton.setVelocities(np.zeros(self.n))
        self.skeleton.setAccelerations(np.zeros(self.n))
        return tau


@cache
def robot() -> Robot:
    """The process-wide robot (building a skeleton costs a few milliseconds; queries are cheap)."""
    return Robot()


def rot_y(angle: float) -> np.ndarray:
    """Rotation about world y by ``angle`` (right-handed)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


#: The end-effector rotation of a hand pointing straight down, closing along world y.
DOWN = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])


def hand_rotation(phi: float) -> np.ndarray:
    """End-effector rotation for a hand whose approach is tilted by ``phi`` in the image plane.

    ``phi`` uses the scene's angle convention (counter-clockwise as the camera sees it, about
    -y): phi = 0 points the fingers down; a block held at relative angle ``a`` then has world
    angle ``phi + a``.
    """
    return rot_y(-phi) @ DOWN
