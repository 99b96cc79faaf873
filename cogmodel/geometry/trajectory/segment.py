"""What a trajectory segment is: its settings, the arms' motions it joins, and its solution."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cogmodel.geometry.robot import FINGER_OPEN
from cogmodel.scene import Block, Pose


@dataclass(frozen=True)
class TrajectorySettings:
    """Discretisation and tolerances of a segment. Times in s, lengths in m, angles in rad."""

    steps: int = 20
    duration: float = 1.0
    waypoint_steps: int = 3
    clearance: float = 0.005
    #: Least distance between the two palm centres: two palm radii plus the clearance. The palm
    #: spheres stand for hands 3 cm thick in the image plane, so both hands can grasp two
    #: neighbouring blocks at once (centres 5 cm apart), as people do.
    separation: float = 0.045
    tolerance: float = 1e-3
    out_of_plane: float = 0.1
    max_iterations: int = 12
    trust_region: float = 0.3
    #: A feasible iterate is polished (see ``scp._polish``) until its program predicts a decrease
    #: of the merit below this share of it (a stationary point), solving at most
    #: ``polish_iterations`` programs (on problem 7 at most 24 were needed, median 5).
    polish_tolerance: float = 1e-7
    polish_iterations: int = 40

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
    fingers: tuple[float, float] = (FINGER_OPEN, FINGER_OPEN)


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
