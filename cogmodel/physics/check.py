"""The one entry point: is a configuration stable, in which engine."""

from __future__ import annotations

import math

from cogmodel.physics.dart import dart_simulation
from cogmodel.physics.pymunk2d import PymunkSimulation
from cogmodel.physics.result import ENGINES, StabilityResult, StabilitySettings
from cogmodel.physics.simulate import Simulation, run
from cogmodel.scene import Scene

DEFAULT_SETTINGS = StabilitySettings()


def check_stability(
    scene: Scene,
    *,
    engine: str = "dart",
    held: frozenset[str] = frozenset(),
    settle: bool = False,
    settings: StabilitySettings | None = None,
) -> StabilityResult:
    """Simulate the scene from rest and judge it by the kinetic-energy statistic.

    ``held`` blocks are fixed where they are (a hand holds them) but still collide and carry
    others. With ``settle`` an unstable scene is simulated until the blocks rest, and the result's
    poses are where they came to lie (the model's "recoverable falls").
    """
    settings = settings or DEFAULT_SETTINGS
    for b in scene.blocks:
        if not all(math.isfinite(v) for v in (b.pose.x, b.pose.z, b.pose.angle)):
            raise ValueError(f"scene {scene.id!r}: block {b.name} has a non-finite pose {b.pose}")
    unknown = held - set(scene.names)
    if unknown:
        raise ValueError(f"scene {scene.id!r} has no blocks {sorted(unknown)} to hold")
    if engine not in ENGINES:
        raise ValueError(f"unknown physics engine {engine!r} (choose from {', '.join(ENGINES)})")
    if all(name in held for name in scene.names):
        # Nothing can move: no simulation needed.
        poses = tuple((b.name, b.pose) for b in scene.blocks)
        return StabilityResult(True, 0.0, poses, engine, stopped_early=True)
    sim: Simulation = (
        dart_simulation(scene, held, settings)
        if engine == "dart"
        else PymunkSimulation(scene, held, settings)
    )
    return run(sim, settings, engine, settle)
