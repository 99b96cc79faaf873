"""Symbolic relations read off metric poses: orientation classes and what rests on what.

The planner starts from these, so the rules are explicit and documented here:

* Orientation: the angle is reduced to (-pi/2, pi/2]; within ``tolerances.angle`` of 0 the block
  is ``upright``, within it of +-pi/2 ``lying``, otherwise ``tilted``.
* A block rests on the ``table`` when its lowest corner is within ``tolerances.contact`` of z = 0.
* A block A rests on block B when they touch (gap <= ``tolerances.contact``) and B carries A:
  either the contact normal from B to A points up (``n_z >= 0.7``, B's top face under A), or the
  contact is on a side (``|n_z| < 0.7``) and A is tilted towards B, i.e. A leans on B. A block
  standing upright beside another, or one pressing down on B from above, does not rest on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np

from cogmodel.scene.model import TABLE, Block, Scene
from cogmodel.scene.planar import Contact, contact

Orientation = Literal["upright", "lying", "tilted"]

#: |n_z| at or above this marks a contact as a top/bottom (stacking) contact.
STACKING_NORMAL_Z = 0.7


def reduced_angle(angle: float) -> float:
    """The angle modulo pi, in (-pi/2, pi/2]: a box looks the same turned half a revolution."""
    a = math.remainder(angle, math.pi)
    return math.pi / 2 if math.isclose(a, -math.pi / 2) else a


def orientation(block: Block, angle_tolerance: float) -> Orientation:
    """The orientation class of a block."""
    a = abs(reduced_angle(block.pose.angle))
    if a <= angle_tolerance:
        return "upright"
    if a >= math.pi / 2 - angle_tolerance:
        return "lying"
    return "tilted"


def lean_direction(block: Block, angle_tolerance: float) -> int:
    """+1 if a tilted block's top points to +x, -1 if to -x, 0 if it is not tilted."""
    if orientation(block, angle_tolerance) != "tilted":
        return 0
    return -1 if reduced_angle(block.pose.angle) > 0 else 1


@dataclass(frozen=True)
class Relations:
    """Orientation and supports of every block of a scene, with the contacts they came from."""

    scene: Scene

    @cached_property
    def contacts(self) -> dict[tuple[str, str], Contact]:
        """Contact for each ordered pair (a, b), normal pointing from b to a."""
        out: dict[tuple[str, str], Contact] = {}
        blocks = self.scene.blocks
        corners = {b.name: b.corners() for b in blocks}
        for i, a in enumerate(blocks):
            for b in blocks[i + 1 :]:
                c = contact(corners[a.name], corners[b.name])
                out[(a.name, b.name)] = c
                out[(b.name, a.name)] = Contact(c.gap, (-c.normal[0], -c.normal[1]))
        return out

    def orientation(self, name: str) -> Orientation:
        return orientation(self.scene.block(name), self.scene.tolerances.angle)

    def touches_table(self, name: str) -> bool:
        return bool(self.scene.block(name).corners()[:, 1].min() <= self.scene.tolerances.contact)

    def rests_on(self, name: str) -> tuple[str, ...]:
        """What the block rests on: ``table`` first if it touches it, then block names in order."""
        tol = self.scene.tolerances
        block = self.scene.block(name)
        lean = lean_direction(block, tol.angle)
        supports: list[str] = [TABLE] if self.touches_table(name) else []
        for other in self.scene.blocks:
            if other.name == name:
                continue
            c = self.contacts[(name, other.name)]
            if c.gap > tol.contact:
                continue
            nx, nz = c.normal
            if nz >= STACKING_NORMAL_Z or (abs(nz) < STACKING_NORMAL_Z and lean * nx < 0):
                supports.append(other.name)
        return tuple(supports)

    def supported_by(self, name: str) -> tuple[str, ...]:
        """The blocks that rest on the given one."""
        return tuple(b.name for b in self.scene.blocks if name in self.rests_on(b.name))

    def max_penetration(self) -> tuple[float, tuple[str, str] | None]:
        """The deepest overlap between two blocks (metres, >= 0) and the pair it is between."""
        worst, pair = 0.0, None
        for (a, b), c in self.contacts.items():
            if a < b and -c.gap > worst:
                worst, pair = -c.gap, (a, b)
        return worst, pair


def relations(scene: Scene) -> Relations:
    """The derived relations of a scene (computed lazily and cached on the returned object)."""
    return Relations(scene)


def lowest_point(block: Block) -> float:
    """Height of the lowest corner of a block above the table (metres)."""
    return float(np.min(block.corners()[:, 1]))
