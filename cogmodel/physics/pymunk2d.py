"""The ablation engine: pymunk (Chipmunk2D) in the image plane.

pymunk's axes are the image plane's (x right, y up = the scene's z) and its angles are
counter-clockwise, so poses map one to one. A block is a box polygon of (width, height) with the
box moment of inertia; held blocks are kinematic bodies that never move (infinite mass, they
still collide); the table is a static box whose top is y = 0.

Numerics: gravity 9.81 m/s^2, restitution 0, a 1 ms step (0.5 ms in the reference settings),
30 solver iterations. Chipmunk multiplies the two shapes' friction coefficients, so every shape
gets sqrt(friction) and every contact the table's value. Its default collision slop (0.1 length
units, made for pixels) would let a 5 cm block sink 10 cm; here it is 0.5 mm.

Corners are rounded by 0.2 mm (the outer size stays the block's). With sharp corners Chipmunk
gives a corner-on-corner contact the normal of one of the two faces, so two blocks leaning on
each other top corner to top corner (configuration 7 of the paper's set, an upside-down V) slide
apart, while DART's 3D edge-edge contact holds them, as real blocks are held. The rounding moves
the tipping point of a block on a block edge inwards by ~0.3 mm, far below what photos resolve.
"""

from __future__ import annotations

import math

import pymunk

from cogmodel.physics.result import StabilitySettings
from cogmodel.physics.simulate import planar_angle
from cogmodel.scene import Pose, Scene

GRAVITY = 9.81
COLLISION_SLOP = 0.0005
CORNER_RADIUS = 0.0002
_TABLE_SIZE = (4.0, 0.2)


class PymunkSimulation:
    """A scene in a fresh pymunk space (building one costs microseconds, so none is reused)."""

    def __init__(self, scene: Scene, held: frozenset[str], settings: StabilitySettings) -> None:
        self.time_step = settings.pymunk_time_step
        self.space = pymunk.Space()
        self.space.gravity = (0.0, -GRAVITY)
        self.space.iterations = settings.pymunk_iterations
        self.space.collision_slop = COLLISION_SLOP
        friction = math.sqrt(scene.table.friction)

        half, depth = _TABLE_SIZE[0] / 2, _TABLE_SIZE[1]
        corners = [(-half, -depth), (half, -depth), (half, 0.0), (-half, 0.0)]
        table = pymunk.Poly(self.space.static_body, corners)
        self._configure(table, friction)
        self.space.add(table)

        self.names = scene.names
        self.initial_angles = tuple(b.pose.angle for b in scene.blocks)
        self.bodies: list[pymunk.Body] = []
        self.free: list[pymunk.Body] = []
        for block in scene.blocks:
            size = (block.width, block.height)
            if block.name in held:
                body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            else:
                body = pymunk.Body(block.mass, pymunk.moment_for_box(block.mass, size))
                self.free.append(body)
            body.position = (block.pose.x, block.pose.z)
            body.angle = block.pose.angle
            core = (block.width - 2 * CORNER_RADIUS, block.height - 2 * CORNER_RADIUS)
            shape = pymunk.Poly.create_box(body, core, CORNER_RADIUS)
            self._configure(shape, friction)
            self.space.add(body, shape)
            self.bodies.append(body)

    @staticmethod
    def _configure(shape: pymunk.Shape, friction: float) -> None:
        shape.friction = friction
        shape.elasticity = 0.0

    def step(self) -> None:
        self.space.step(self.time_step)

    def kinetic_energy(self) -> float:
        # Not Body.kinetic_energy: Chipmunk's cpBodyKineticEnergy leaves out the factor 1/2.
        return sum(
            0.5 * (b.mass * b.velocity.length_squared + b.moment * b.angular_velocity**2)
            for b in self.free
        )

    def poses(self) -> tuple[tuple[str, Pose], ...]:
        return tuple(
            (name, Pose(b.position.x, b.position.y, planar_angle(angle0, b.angle)))
            for name, angle0, b in zip(self.names, self.initial_angles, self.bodies, strict=True)
        )
