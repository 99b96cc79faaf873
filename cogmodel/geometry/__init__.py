"""Stage 3: the geometric solver -- a DART two-arm robot, keyframes by IK, trajectories by SCP.

Entry points: :func:`execute` (a whole plan), and for the model layer's interleaved physics
:func:`initial_state`, :func:`advance` (one timestamp), :func:`with_scene` and :func:`lifted`.
"""

from cogmodel.geometry.motion import (
    GeometrySettings,
    Motion,
    MotionState,
    StepOutcome,
    advance,
    execute,
    initial_state,
    lifted,
    with_scene,
)
from cogmodel.geometry.robot import ARMS, Robot, RobotSpec, robot
from cogmodel.geometry.trajectory import TrajectorySettings

__all__ = [
    "ARMS",
    "GeometrySettings",
    "Motion",
    "MotionState",
    "Robot",
    "RobotSpec",
    "StepOutcome",
    "TrajectorySettings",
    "advance",
    "execute",
    "initial_state",
    "lifted",
    "robot",
    "with_scene",
]
