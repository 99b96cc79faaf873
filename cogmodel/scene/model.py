"""Plain values for blocks, the table, scenes and problems.

Everything here is a frozen dataclass so that a scene can be hashed (for the cache) and passed
between stages without anyone mutating it. Units are SI: metres, kilograms, radians.

Coordinates are those of the photos (the image plane): ``x`` along the table, positive to the
right as seen by the camera, 0 at the middle designated spot; ``z`` up, 0 on the table surface.
A block's ``angle`` rotates it about the depth axis, counter-clockwise as seen by the camera:
0 = upright (long axis vertical), +pi/2 = lying, and a small positive angle tips its top to the
left (towards -x). The third axis ``y`` (depth, away from the camera) is 0 for every block.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

#: Default block size (height, width, depth) in metres: the paper's 10 x 5 x 5 cm blocks.
DEFAULT_SIZE: tuple[float, float, float] = (0.10, 0.05, 0.05)
#: Default block mass in kg (the paper: "weighed about 50 grams").
DEFAULT_MASS: float = 0.05
#: The table surface is the name ``table`` in support relations.
TABLE = "table"


@dataclass(frozen=True)
class Pose:
    """A planar pose: centre ``(x, z)`` in metres, ``angle`` in radians about the depth axis."""

    x: float
    z: float
    angle: float = 0.0

    def rotation(self) -> np.ndarray:
        """2x2 rotation matrix taking block-local (width, height) axes to world (x, z)."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class Block:
    """A rigid box. ``size`` is (height, width, depth): height along the block's own long axis."""

    name: str
    colour: str
    pose: Pose
    size: tuple[float, float, float] = DEFAULT_SIZE
    mass: float = DEFAULT_MASS

    @property
    def height(self) -> float:
        return self.size[0]

    @property
    def width(self) -> float:
        return self.size[1]

    @property
    def depth(self) -> float:
        return self.size[2]

    def corners(self) -> np.ndarray:
        """The four corners in the image plane, shape (4, 2), counter-clockwise from bottom-left."""
        hw, hh = self.width / 2, self.height / 2
        local = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
        return local @ self.pose.rotation().T + np.array([self.pose.x, self.pose.z])

    def moved(self, pose: Pose) -> Block:
        """The same block at another pose."""
        return replace(self, pose=pose)


@dataclass(frozen=True)
class Table:
    """The table: its designated spots and the usable stretch of its surface (both in x, metres)."""

    spots: tuple[float, ...] = (-0.125, 0.0, 0.125)
    x_min: float = -0.30
    x_max: float = 0.30
    #: Wood-on-wood Coulomb friction used by both physics engines (dimensionless).
    friction: float = 0.5


@dataclass(frozen=True)
class Tolerances:
    """Metric tolerances for reading relations off measured poses.

    ``contact``: two surfaces closer than this touch (photo measurements are good to ~2-3 mm).
    ``penetration``: overlap deeper than this is an encoding error, not a contact.
    ``angle``: a block within this of 0 (or pi/2) counts as upright (or lying); also how close
    a pose angle must be to its target to count as "in place".
    ``position``: how close a block centre must be to its target to count as "in place".
    """

    contact: float = 0.003
    penetration: float = 0.002
    angle: float = math.radians(8.0)
    position: float = 0.01


#: Configurations are named by the problem file: integers in the paper's set, any string elsewhere.
ConfigId = int | str


@dataclass(frozen=True)
class Scene:
    """One configuration of blocks on the table."""

    id: ConfigId
    blocks: tuple[Block, ...]
    table: Table = field(default_factory=Table)
    tolerances: Tolerances = field(default_factory=Tolerances)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.blocks)

    def block(self, name: str) -> Block:
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(f"scene {self.id!r} has no block {name!r}")

    def with_poses(self, poses: dict[str, Pose], id: ConfigId | None = None) -> Scene:
        """A copy with some blocks moved (e.g. the settled poses after a simulation)."""
        blocks = tuple(b.moved(poses[b.name]) if b.name in poses else b for b in self.blocks)
        return replace(self, blocks=blocks, id=self.id if id is None else id)

    def without(self, *names: str) -> Scene:
        """A copy with the named blocks taken away (e.g. a support removed, for tests)."""
        return replace(self, blocks=tuple(b for b in self.blocks if b.name not in names))


@dataclass(frozen=True)
class Problem:
    """Re-arrange ``initial`` into ``target``; both hold the same blocks."""

    id: int
    initial: Scene
    target: Scene


@dataclass(frozen=True)
class ProblemSet:
    """A problem file: its configurations and the problems between them."""

    source: str
    configurations: tuple[Scene, ...]
    problems: tuple[Problem, ...]

    def configuration(self, id: ConfigId) -> Scene:
        for c in self.configurations:
            if c.id == id:
                return c
        raise KeyError(f"{self.source}: no configuration {id!r}")

    def problem(self, id: int) -> Problem:
        for p in self.problems:
            if p.id == id:
                return p
        raise KeyError(f"{self.source}: no problem {id!r}")
