"""The stability verdict and the settings it was computed with (plain frozen values)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from cogmodel.scene import Pose, Scene

#: Readings below this (J) are a resting scene's solver noise (see :mod:`cogmodel.physics`);
#: reports print them as "< 1e-6 J".
ENERGY_FLOOR = 1e-6

#: After a fall, a free block that moved less than this (m, rad) stays where it was, and a block
#: that came to rest within this angle of lying or upright is turned exactly there. Below it
#: lies the simulation's settling drift (in problem 26 a block crept 0.7 mm and 4e-4 rad while
#: another fell), whose digits are chaotic: a 1e-9 m shift of the scene moved them by 1e-4 and
#: so flipped later grasp choices between mirror-image tilts (issue 15). A millimetre and a
#: degree are far below what the model reads as a displacement (the scene's tolerances, 1 cm
#: and 8 deg) and within the photos' precision (2-3 mm).
DRIFT = (1e-3, math.radians(1.0))


class SimulationError(RuntimeError):
    """An engine produced non-finite motion: a failure to report for that scene, not a verdict."""


@dataclass(frozen=True)
class StabilitySettings:
    """Parameters of the check; the defaults are the paper's (see :mod:`cogmodel.physics`).

    ``threshold`` (J), ``duration`` and ``burn_in`` (s) and ``sample_rate`` (Hz) define the
    statistic. The rest are numerics: engine time steps, and the early stop, which ends a check
    once the blocks have been nearly still (total kinetic energy below ``rest_energy`` J, and not
    growing) for ``rest_window`` s. ``dart_collision`` names DART's collision detector ("dart",
    "fcl", "bullet", "ode"); ``reuse_worlds`` keeps one DART world per block signature between
    checks. ``settle_cap`` bounds the simulated time when the settled
    poses of an unstable scene are asked for.
    """

    threshold: float = 0.1
    duration: float = 1.0
    burn_in: float = 0.1
    sample_rate: float = 1000.0
    dart_time_step: float = 0.003
    pymunk_time_step: float = 0.001
    pymunk_iterations: int = 30
    dart_collision: str = "dart"
    reuse_worlds: bool = True
    early_stop: bool = True
    rest_energy: float = 1e-7
    rest_window: float = 0.05
    settle_cap: float = 5.0

    def __post_init__(self) -> None:
        if not 0 <= self.burn_in < self.duration:
            raise ValueError(f"need 0 <= burn_in < duration, got {self.burn_in}, {self.duration}")
        for name in ("threshold", "sample_rate", "dart_time_step", "pymunk_time_step"):
            if getattr(self, name) <= 0:
                raise ValueError(f"StabilitySettings.{name} must be positive")
        if self.dart_collision not in ("dart", "fcl", "bullet", "ode"):
            raise ValueError(f"unknown DART collision detector {self.dart_collision!r}")
        if self.settle_cap < self.duration:
            raise ValueError("StabilitySettings.settle_cap must be at least the duration")

    @property
    def samples(self) -> int:
        """Number of kinetic-energy samples in the statistic: t = burn_in + k / sample_rate."""
        return round((self.duration - self.burn_in) * self.sample_rate)

    def reference(self) -> StabilitySettings:
        """The slow settings fast verdicts are checked against: 1 ms / 0.5 ms steps, a fresh
        world per check, no early stop."""
        return replace(
            self,
            dart_time_step=0.001,
            pymunk_time_step=0.0005,
            reuse_worlds=False,
            early_stop=False,
        )


@dataclass(frozen=True)
class StabilityResult:
    """Whether a configuration stands, with the statistic and where the blocks ended up."""

    stable: bool
    #: Sum of the free blocks' kinetic energy sampled over [burn_in, duration) (J); a partial sum
    #: if the check stopped early.
    energy: float
    #: Planar poses of all blocks (scene order) when the simulation stopped.
    final_poses: tuple[tuple[str, Pose], ...]
    engine: str
    stopped_early: bool

    def final_scene(self, scene: Scene) -> Scene:
        """The scene with its blocks where the simulation left them."""
        return scene.with_poses(dict(self.final_poses))

    def settled_scene(self, scene: Scene, held: frozenset[str] = frozenset()) -> Scene:
        """The scene a plan goes on from after a fall: the blocks where the simulation left
        them, less the settling drift (see :data:`DRIFT`); held blocks stay in the hand."""
        position, angle = DRIFT
        quarter = math.pi / 2
        poses = {}
        for name, end in self.final_poses:
            if name in held:
                continue
            start = scene.block(name).pose
            if math.hypot(end.x - start.x, end.z - start.z) < position and (
                abs(end.angle - start.angle) < angle
            ):
                continue
            k = round(end.angle / quarter)
            if abs(end.angle - k * quarter) < angle:
                end = Pose(end.x, end.z, k * quarter)
            poses[name] = end
        return scene.with_poses(poses)
