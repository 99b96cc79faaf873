"""The one entry point: is a configuration stable, in which engine."""

from __future__ import annotations

import math

from cogmodel.physics.engines import DART, Engine
from cogmodel.physics.result import StabilityResult, StabilitySettings
from cogmodel.physics.simulate import run
from cogmodel.scene import Scene

DEFAULT_SETTINGS = StabilitySettings()


def check_stability(
    scene: Scene,
    *,
    engine: Engine = DART,
    held: frozenset[str] = frozenset(),
    settle: bool = False,
    settings: StabilitySettings | None = None,
) -> StabilityResult:
    """Simulate the scene from rest and judge it by the kinetic-energy statistic.

    ``held`` blocks are fixed where they are (a hand holds them) but still collide and carry
    others. With ``settle`` an unstable scene is simulated until the blocks rest, and the result's
    poses are where they came to lie.
    """
    settings = settings or DEFAULT_SETTINGS
    return check_thresholds(
        scene, (settings.threshold,), engine=engine, held=held, settle=settle, settings=settings
    )[0]


def check_thresholds(
    scene: Scene,
    thresholds: tuple[float, ...],
    *,
    engine: Engine = DART,
    held: frozenset[str] = frozenset(),
    settle: bool = False,
    settings: StabilitySettings | None = None,
) -> tuple[StabilityResult, ...]:
    """:func:`check_stability` at each of ``thresholds`` (``settings``' own is not read), from
    one simulation (:func:`~cogmodel.physics.simulate.run`): the specification
    curve's thresholds cost one simulation, not three."""
    settings = settings or DEFAULT_SETTINGS
    for b in scene.blocks:
        if not all(math.isfinite(v) for v in (b.pose.x, b.pose.z, b.pose.angle)):
            raise ValueError(f"scene {scene.id!r}: block {b.name} has a non-finite pose {b.pose}")
    unknown = held - set(scene.names)
    if unknown:
        raise ValueError(f"scene {scene.id!r} has no blocks {sorted(unknown)} to hold")
    if all(name in held for name in scene.names):
        # Nothing can move: no simulation needed.
        poses = tuple((b.name, b.pose) for b in scene.blocks)
        return (StabilityResult(True, 0.0, poses, engine.name, stopped_early=True),) * len(
            thresholds
        )
    sim = engine.simulation(scene, held, settings)
    return run(sim, settings, engine.name, settle, thresholds)


def displaced(before: Scene, after: Scene, held: frozenset[str]) -> tuple[str, ...]:
    """The free blocks that moved beyond the scene's tolerances (position, angle)."""
    tol = before.tolerances
    out = []
    for b in before.blocks:
        if b.name in held:
            continue
        a = after.block(b.name).pose
        moved = math.hypot(a.x - b.pose.x, a.z - b.pose.z) > tol.position
        if moved or abs(a.angle - b.pose.angle) > tol.angle:
            out.append(b.name)
    return tuple(out)
