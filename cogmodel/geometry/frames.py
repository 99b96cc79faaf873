"""Planar rigid transforms in the image plane, and the hand's pose in it.

A hand pose is a :class:`~cogmodel.scene.Pose` too: ``(x, z)`` is the grasp centre (between the
fingertips) and ``angle`` the hand's tilt ``phi`` in the scene's convention (0 = fingers pointing
down). In the hand's own frame the fingers point along -z, so the palm sits at ``(0, +finger)``.
"""

from __future__ import annotations

import math

import numpy as np

from cogmodel.geometry.robot import hand_rotation
from cogmodel.scene import Pose


def compose(a: Pose, b: Pose) -> Pose:
    """Pose ``b`` given in frame ``a``, expressed in the world."""
    dx, dz = a.rotation() @ np.array([b.x, b.z])
    return Pose(a.x + float(dx), a.z + float(dz), a.angle + b.angle)


def relative(a: Pose, b: Pose) -> Pose:
    """Pose of ``b`` in the frame of ``a`` (so that ``compose(a, relative(a, b)) == b``)."""
    dx, dz = a.rotation().T @ np.array([b.x - a.x, b.z - a.z])
    return Pose(float(dx), float(dz), b.angle - a.angle)


def shifted(pose: Pose, dx: float, dz: float) -> Pose:
    """``pose`` moved by (dx, dz) in the world, not turned."""
    return Pose(pose.x + dx, pose.z + dz, pose.angle)


def local_point(frame: Pose, x: float, z: float) -> np.ndarray:
    """A point given in ``frame``, in world (x, z)."""
    return np.array([frame.x, frame.z]) + frame.rotation() @ np.array([x, z])


def hand_goal(hand: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The 3D goal (grasp-centre position at depth y = 0, end-effector rotation) of a hand pose."""
    return np.array([hand.x, 0.0, hand.z]), hand_rotation(hand.angle)


def planar_hand(position: np.ndarray, rotation: np.ndarray) -> Pose:
    """The planar hand pose of a 3D end-effector pose (its approach axis projected on x-z)."""
    approach = rotation[:, 2]
    return Pose(float(position[0]), float(position[2]), math.atan2(approach[0], -approach[2]))


def wrap(angle: float) -> float:
    """The angle in (-pi, pi]."""
    return math.remainder(angle, 2 * math.pi)
