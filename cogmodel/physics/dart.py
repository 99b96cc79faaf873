"""The main engine: DART, in 3D, blocks at depth y = 0.

Axes: DART's x is the image x, z is up, y is depth (away from the camera, which looks along +y).
A planar angle ``a`` (counter-clockwise as the camera sees it, top towards -x for a > 0) is the
rotation by ``-a`` about +y, ``R = [[cos a, 0, -sin a], [0, 1, 0], [sin a, 0, cos a]]``; it is
read back as ``atan2(R[2, 0], R[0, 0])``. A block's box is (width, depth, height) along the
body's (x, y, z) at angle 0, with the box inertia of its mass.

Numerics, chosen with the benchmark (``benchmarks/bench_stability.py``): DART's own collision
detector (FCL, Bullet and ODE gave the same verdicts at about the same speed, but with FCL and
ODE resting stacks start with jolts of 1e-6 to 1e-5 J where DART's reads ~1e-14 J), restitution 0,
Coulomb
friction ``scene.table.friction`` on every shape (DART combines two shapes' coefficients by
taking the smaller, so every contact gets exactly that value; measured: a block sliding at 1 m/s
stops after v^2 / (2 mu g)). Time step 3 ms (1 ms in the reference settings): verdicts and the
statistic of falls match the 1 ms reference; at 4-5 ms settled blocks sink ~1 mm into the table.

Speed: a world is built once per block signature (sizes, masses) and reused: a check only
writes positions and (if it changed) friction, zeroes velocities, sets which skeletons are
immobile (held) and resets the clock. Reuse does not change results (tested against a fresh world).
"""

from __future__ import annotations

import math
from functools import lru_cache

import dartpy as dart
import numpy as np

from cogmodel.physics.result import StabilitySettings
from cogmodel.physics.simulate import planar_angle
from cogmodel.scene import Pose, Scene

GRAVITY = 9.81
#: The table: a static box whose top face is z = 0, much larger than anything placed on it.
_TABLE_SIZE = (4.0, 2.0, 0.2)

_Signature = tuple[str, tuple[tuple[tuple[float, float, float], float], ...]]
_DETECTORS = {
    "dart": dart.simulation.CollisionDetectorType.DART,
    "fcl": dart.simulation.CollisionDetectorType.FCL,
    "bullet": dart.simulation.CollisionDetectorType.BULLET,
    "ode": dart.simulation.CollisionDetectorType.ODE,
}


def _isometry(pose: Pose) -> dart.math.Isometry3:
    c, s = math.cos(pose.angle), math.sin(pose.angle)
    tf = dart.math.Isometry3()
    tf.set_rotation(np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]))
    tf.set_translation(np.array([pose.x, 0.0, pose.z]))
    return tf


def _box_skeleton(
    name: str, extents: tuple[float, float, float], mass: float, friction: float, free: bool
) -> tuple[dart.dynamics.Skeleton, dart.dynamics.Joint, dart.dynamics.DynamicsAspect]:
    skeleton = dart.dynamics.Skeleton(name)
    joint, body = (
        skeleton.createFreeJointAndBodyNodePair()
        if free
        else skeleton.createWeldJointAndBodyNodePair()
    )
    shape = dart.dynamics.BoxShape(np.array(extents))
    node = body.createShapeNode(shape)
    node.createCollisionAspect()
    dynamics = node.createDynamicsAspect()
    dynamics.setFrictionCoeff(friction)
    dynamics.setRestitutionCoeff(0.0)
    inertia = dart.dynamics.Inertia()
    inertia.setMass(mass)
    inertia.setMoment(shape.computeInertia(mass))
    body.setInertia(inertia)
    return skeleton, joint, dynamics


class DartWorld:
    """A DART world holding a table and one free box per block of a signature."""

    def __init__(self, signature: _Signature) -> None:
        detector, blocks = signature
        friction = 0.5  # set per scene in load()
        self.world = dart.simulation.World()
        self.world.setGravity(np.array([0.0, 0.0, -GRAVITY]))
        self.world.setCollisionDetector(_DETECTORS[detector])
        table, table_joint, table_dynamics = _box_skeleton(
            "table", _TABLE_SIZE, 1.0, friction, free=False
        )
        self.friction = friction
        self.dynamics = [table_dynamics]
        table_joint.setTransformFromParentBodyNode(_isometry(Pose(0.0, -_TABLE_SIZE[2] / 2, 0.0)))
        self.world.addSkeleton(table)
        self.skeletons: list[dart.dynamics.Skeleton] = []
        self.joints: list[dart.dynamics.Joint] = []
        for i, ((height, width, depth), mass) in enumerate(blocks):
            skeleton, joint, dynamics = _box_skeleton(
                f"block{i}", (width, depth, height), mass, friction, free=True
            )
            self.dynamics.append(dynamics)
            self.world.addSkeleton(skeleton)
            self.skeletons.append(skeleton)
            self.joints.append(joint)
        self.names: tuple[str, ...] = ()
        self.initial_angles: tuple[float, ...] = ()
        self.free: list[dart.dynamics.Skeleton] = []
        self.time_step = 0.0

    def load(self, scene: Scene, held: frozenset[str], time_step: float) -> None:
        """Put the scene's blocks at their poses, at rest; held blocks become immobile."""
        self.world.reset()
        if scene.table.friction != self.friction:
            for dynamics in self.dynamics:
                dynamics.setFrictionCoeff(scene.table.friction)
            self.friction = scene.table.friction
        self.world.setTimeStep(time_step)
        self.time_step = time_step
        self.names = scene.names
        self.initial_angles = tuple(b.pose.angle for b in scene.blocks)
        self.free = []
        for block, skeleton, joint in zip(scene.blocks, self.skeletons, self.joints, strict=True):
            skeleton.setMobile(True)  # positions of an immobile skeleton are still set below
            joint.setPositions(dart.dynamics.FreeJoint.convertToPositions(_isometry(block.pose)))
            skeleton.resetVelocities()
            skeleton.resetAccelerations()
            skeleton.clearExternalForces()
            skeleton.clearConstraintImpulses()
            if block.name in held:
                skeleton.setMobile(False)
            else:
                self.free.append(skeleton)

    def step(self) -> None:
        self.world.step()

    def kinetic_energy(self) -> float:
        return sum(s.computeKineticEnergy() for s in self.free)

    def poses(self) -> tuple[tuple[str, Pose], ...]:
        out = []
        for name, angle0, skeleton in zip(
            self.names, self.initial_angles, self.skeletons, strict=True
        ):
            tf = skeleton.getBodyNode(0).getTransform()
            r, p = tf.rotation(), tf.translation()
            angle = planar_angle(angle0, math.atan2(r[2, 0], r[0, 0]))
            out.append((name, Pose(float(p[0]), float(p[2]), angle)))
        return tuple(out)


def signature(scene: Scene, detector: str) -> _Signature:
    """What a reusable world depends on: detector, each block's size and mass in order (friction
    is written into the world's shapes at each load, so perceptual samples share one world)."""
    return detector, tuple((b.size, b.mass) for b in scene.blocks)


@lru_cache(maxsize=16)
def _cached_world(sig: _Signature) -> DartWorld:
    return DartWorld(sig)


def dart_simulation(scene: Scene, held: frozenset[str], settings: StabilitySettings) -> DartWorld:
    """The scene loaded into DART (into a cached world if ``settings.reuse_worlds``).

    Cached worlds are shared state: run parallel checks in separate processes, not threads.
    """
    sig = signature(scene, settings.dart_collision)
    world = _cached_world(sig) if settings.reuse_worlds else DartWorld(sig)
    world.load(scene, held, settings.dart_time_step)
    return world
