"""Physics engines as values: each knows how to load a scene into a :class:`Simulation`.

An engine is a part of a model, not a label: :func:`cogmodel.physics.check_stability` and the
model's ``Physics`` part call ``engine.simulation(...)`` and never dispatch on a name. The
names in :data:`ENGINES` exist only for the command line and the reports.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

from cogmodel.physics.dart import dart_simulation
from cogmodel.physics.pymunk2d import PymunkSimulation
from cogmodel.physics.result import StabilitySettings
from cogmodel.physics.simulate import Simulation
from cogmodel.scene import Scene


class Engine(Protocol):
    """Loads a scene (``held`` blocks fixed in place) for one stability check."""

    name: ClassVar[str]

    def simulation(
        self, scene: Scene, held: frozenset[str], settings: StabilitySettings
    ) -> Simulation: ...


@dataclass(frozen=True)
class Dart:
    """DART in 3D, the paper's engine (its numerics: ``StabilitySettings.dart_*``)."""

    name: ClassVar[str] = "dart"
    simulation = staticmethod(dart_simulation)


@dataclass(frozen=True)
class Pymunk:
    """pymunk in the 2D plane of the blocks, the ablation (``StabilitySettings.pymunk_*``)."""

    name: ClassVar[str] = "pymunk"
    simulation = staticmethod(PymunkSimulation)


DART = Dart()
PYMUNK = Pymunk()
#: The engines by their command-line names.
ENGINES: dict[str, Engine] = {e.name: e for e in (DART, PYMUNK)}
