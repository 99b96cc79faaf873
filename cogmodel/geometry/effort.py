"""Effort and mechanical work of a trajectory, from DART's mass matrix and inverse dynamics.

* effort (J s): the time integral of kinetic energy, 0.5 qdot^T M(q) qdot of the robot plus
  0.5 m v^2 + 0.5 I w^2 of every held block (I about the depth axis);
* work (J): the time integral of the absolute joint powers |tau_i qdot_i| (tau from inverse
  dynamics under gravity) plus the absolute power |F . v| the hands spend on the held blocks
  (F = m (a + g)): lifting and lowering both cost, as for a muscle.
Velocities and accelerations are finite differences on the trajectory's time grid.
"""

from __future__ import annotations

import numpy as np

from cogmodel.geometry.robot import robot
from cogmodel.scene import Block

GRAVITY = 9.81


def trajectory_effort(
    q: np.ndarray, dt: float, held: dict[str, tuple[Block, np.ndarray]]
) -> tuple[float, float]:
    """(effort in J s, work in J) of joints ``q`` (T+1, n) and held blocks' poses (T+1, 3)."""
    rob = robot()
    qd = np.diff(q, axis=0) / dt
    mid = (q[1:] + q[:-1]) / 2
    kinetic = np.array([0.5 * v @ rob.mass_matrix(m) @ v for v, m in zip(qd, mid, strict=True)])
    power = np.zeros(len(q) - 2)
    for t in range(1, len(q) - 1):
        dq = (q[t + 1] - q[t - 1]) / (2 * dt)
        ddq = (q[t + 1] - 2 * q[t] + q[t - 1]) / dt**2
        tau = rob.inverse_dynamics(q[t], dq, ddq)
        power[t - 1] = float(np.sum(np.abs(tau * dq)))
    for block, poses in held.values():
        vel = np.diff(poses, axis=0) / dt
        inertia = block.mass * (block.height**2 + block.width**2) / 12
        kinetic += 0.5 * block.mass * np.sum(vel[:, :2] ** 2, axis=1)
        kinetic += 0.5 * inertia * vel[:, 2] ** 2
        v = (poses[2:, :2] - poses[:-2, :2]) / (2 * dt)
        a = (poses[2:, :2] - 2 * poses[1:-1, :2] + poses[:-2, :2]) / dt**2
        force = block.mass * (a + np.array([0.0, GRAVITY]))
        power += np.abs(np.sum(force * v, axis=1))
    return float(np.sum(kinetic) * dt), float(np.sum(power) * dt)
