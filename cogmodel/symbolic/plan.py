"""A symbolic plan as a skeleton: timestamped moves, the one interface between logic and geometry.

Like rai's KOMO skeleton, a plan is a list of rows ``(t_start, t_end, symbol, objects)``; here a
row is a :class:`Step` whose move happens during ``(t - 1, t]``. The geometric and physical layers
consume plans and never re-derive the logic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from cogmodel.symbolic.names import HANDS

MoveKind = Literal["grasp", "place", "fix", "steady", "release"]


@dataclass(frozen=True, order=True)
class Move:
    """Grasp(obj, hand), Place(obj, support, hand) or Fix(obj, support, hand); or, beyond the
    paper, Steady(obj, hand) and Release(obj, hand): the hand holds ``obj`` still where it is,
    then lets go (see :mod:`cogmodel.symbolic.rules`).

    ``support`` is ``table`` or a block name for place/fix and ``None`` for the others. For a
    Fix onto several supports (a bridge, a block leaning on the table and a block) it names the
    primary block support; the target scene holds the rest. ``carried`` lists the blocks that
    ride along on ``obj`` (a multi-block move); it is set on the grasp and on the place/fix that
    ends it.
    """

    kind: MoveKind
    obj: str
    hand: str
    support: str | None = None
    carried: tuple[str, ...] = ()

    @property
    def multi_block(self) -> bool:
        return bool(self.carried)

    def __str__(self) -> str:
        args = [self.obj] + ([self.support] if self.support is not None else []) + [self.hand]
        return f"{self.kind.capitalize()}({', '.join(args)})"


@dataclass(frozen=True, order=True)
class Step:
    """One skeleton row: ``move`` runs over the time interval (t - 1, t]."""

    t: int
    move: Move

    @property
    def t_start(self) -> int:
        return self.t - 1

    @property
    def t_end(self) -> int:
        return self.t


@dataclass(frozen=True)
class Plan:
    """A scheduled solution of one problem. ``steps`` are sorted by (t, hand)."""

    problem: int
    steps: tuple[Step, ...]

    @property
    def makespan(self) -> int:
        """The paper's complexity score s: the last timestamp."""
        return max((s.t for s in self.steps), default=0)

    @property
    def hands(self) -> tuple[str, ...]:
        """The actuators the plan uses, in :data:`HANDS` order."""
        used = {s.move.hand for s in self.steps}
        return tuple(h for h in HANDS if h in used) + tuple(sorted(used - set(HANDS)))

    @property
    def one_hand(self) -> bool:
        return len(self.hands) == 1

    @property
    def multi_block_moves(self) -> int:
        """Grasps that lift more than one block (each such transport counts once)."""
        return sum(1 for s in self.steps if s.move.kind == "grasp" and s.move.multi_block)

    def at(self, t: int) -> tuple[Move, ...]:
        """The moves that end at timestamp t."""
        return tuple(s.move for s in self.steps if s.t == t)

    def skeleton(self) -> list[tuple[int, int, str, tuple[str, ...]]]:
        """KOMO-style rows (t_start, t_end, symbol, objects)."""
        rows = []
        for s in self.steps:
            objs = (s.move.obj,) + ((s.move.support,) if s.move.support else ()) + (s.move.hand,)
            rows.append((s.t_start, s.t_end, s.move.kind, objs))
        return rows
