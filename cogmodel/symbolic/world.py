"""Building the symbolic world of a problem from its metric scenes.

A :class:`World` holds what never changes while a problem is solved: the blocks, the hands, the
initial and target support relations (read off the metric scenes by
:func:`cogmodel.scene.relations`) and a few metric facts precomputed from the poses, so the rules
(:mod:`cogmodel.symbolic.rules`) never look at geometry. Its ``start`` state reads the scene: a
block whose pose and supports already match the target, and whose supports are themselves in
place, is fixed from the start (problem 1: the blue block never moves).

The physics/model layer can rebuild a state from a settled mid-plan scene with
:func:`world_from_scene` (plus which blocks are held and which are fixed) and replay the rest of a
plan with :func:`~cogmodel.symbolic.rules.apply`.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from functools import cached_property

from cogmodel.errors import CogmodelError
from cogmodel.scene import TABLE, Block, Problem, Scene, Tolerances, relations
from cogmodel.scene.planar import contact
from cogmodel.scene.relations import reduced_angle
from cogmodel.symbolic.names import FIX_RULES, HANDS, FixRule
from cogmodel.symbolic.state import Entry, Fixed, Held, Resting, State, Status


class PlanningError(CogmodelError):
    """A target that cannot be reached, a move that does not apply, or an impossible request."""


@dataclass(frozen=True)
class World:
    """Everything about a problem that stays put during the search.

    ``needs``: per block, the target block supports that must be fixed before it may be fixed --
    all of them except those in a support cycle with it (blocks leaning on each other are fixed
    one after the other, the first against a partner that is not final yet; the physics layer
    judges whether that is stable). ``conflicts`` holds pairs ``(z, obj)`` of block indices: block
    z at its initial pose overlaps obj's target outline. ``rigid_lands`` holds pairs ``(x, obj)``:
    a passenger x carried rigidly on obj from x's initial pose lands on x's target pose when obj
    is fixed. ``angles`` and ``target_angles``: each block's pose angle in the start and the
    target scene; ``angle_tolerance``: the scenes' (see
    :func:`~cogmodel.symbolic.state.known_angle`). ``fix_rule`` and ``rel_conflicts`` (pairs
    ``(z, obj)``: z at its initial pose on obj's support overlaps obj's target place on that
    support) serve the ``relative`` Fix rule. ``steady``: whether the planner offers the
    Steady and Release moves (beyond the paper; see :mod:`cogmodel.symbolic.rules`).
    """

    problem: int
    names: tuple[str, ...]
    hands: tuple[str, ...]
    target_supports: tuple[tuple[str, ...], ...]
    needs: tuple[frozenset[int], ...]
    conflicts: frozenset[tuple[int, int]]
    rigid_lands: frozenset[tuple[int, int]]
    start: State
    angles: tuple[float, ...]
    target_angles: tuple[float, ...]
    angle_tolerance: float
    fix_rule: FixRule = "final"
    rel_conflicts: frozenset[tuple[int, int]] = frozenset()
    steady: bool = False

    @cached_property
    def index(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.names)}

    @cached_property
    def target_blocks(self) -> tuple[frozenset[int], ...]:
        """Per block: the indices of its target block supports (the table left out)."""
        return tuple(
            frozenset(self.index[s] for s in sup if s != TABLE) for sup in self.target_supports
        )

    def single_support(self, i: int) -> int | None:
        """The block i rests on in the target if that is its only support, else None."""
        sup = self.target_supports[i]
        return self.index[sup[0]] if len(sup) == 1 and sup[0] != TABLE else None

    def fix_support(self, i: int) -> str:
        """The support named in Fix(obj, support, hand): the first block support, else table."""
        blocks = [s for s in self.target_supports[i] if s != TABLE]
        return blocks[0] if blocks else TABLE


def _poses_match(a: Block, b: Block, position: float, angle: float) -> bool:
    """Same place within tolerance; a box turned by half a revolution looks the same."""
    d = math.hypot(a.pose.x - b.pose.x, a.pose.z - b.pose.z)
    return d <= position and abs(reduced_angle(a.pose.angle - b.pose.angle)) <= angle


def _carried_pose(x: Block, base_from: Block, base_to: Block, turn: float) -> Block:
    """Where x lands when it rides rigidly on a block moved from ``base_from`` to ``base_to``."""
    c, s = math.cos(turn), math.sin(turn)
    dx, dz = x.pose.x - base_from.pose.x, x.pose.z - base_from.pose.z
    pose = type(x.pose)(
        base_to.pose.x + c * dx - s * dz, base_to.pose.z + s * dx + c * dz, x.pose.angle + turn
    )
    return x.moved(pose)


def _check_target(names: tuple[str, ...], target: Scene) -> None:
    missing = sorted(set(target.names) - set(names))
    if missing:
        raise PlanningError(
            f"target {target.id!r}: block(s) {', '.join(missing)} are not in the initial scene"
        )
    absent = sorted(set(names) - set(target.names))
    if absent:
        raise PlanningError(
            f"target {target.id!r}: no target pose for block(s) {', '.join(absent)}"
        )


def _check_held(
    scene: Scene, hands: tuple[str, ...], held: Mapping[str, str], what: str = "held"
) -> None:
    for hand, name in held.items():
        if hand not in hands:
            raise PlanningError(f"{what}: unknown hand {hand!r} (hands: {', '.join(hands)})")
        if name not in scene.names:
            raise PlanningError(f"{what}: block {name!r} is not in scene {scene.id!r}")
    if len(set(held.values())) != len(held):
        raise PlanningError(f"{what}: a block cannot be in two hands: {held!r}")


def mutual_groups(supports: Mapping[str, tuple[str, ...]]) -> dict[str, frozenset[str]]:
    """Per block, the blocks that support each other with it (a cycle of the support graph, such
    as two blocks leaning on each other in problem 7); a block outside any cycle is alone."""
    reach = {n: {s for s in sup if s in supports} for n, sup in supports.items()}
    grew = True
    while grew:
        grew = False
        for n in reach:
            more = set().union(*(reach[m] for m in reach[n])) - reach[n]
            if more:
                reach[n] |= more
                grew = True
    return {n: frozenset({n} | {m for m in reach[n] if n in reach[m]}) for n in supports}


@dataclass(frozen=True)
class _Scenes:
    """The two scenes of a world read block by block (the facts world building works from)."""

    scene_id: str
    names: tuple[str, ...]
    blocks: dict[str, Block]
    goals: dict[str, Block]
    supports: dict[str, tuple[str, ...]]
    tsupports: dict[str, tuple[str, ...]]
    groups: dict[str, frozenset[str]]
    tol: Tolerances
    fix_rule: FixRule

    @classmethod
    def read(cls, scene: Scene, target: Scene, fix_rule: FixRule) -> _Scenes:
        names = scene.names
        rel, trel = relations(scene), relations(target)
        supports = {n: rel.rests_on(n) for n in names}
        _check_target(names, target)
        tsupports = {n: trel.rests_on(n) for n in names}
        return cls(
            scene.id,
            names,
            {n: scene.block(n) for n in names},
            {n: target.block(n) for n in names},
            supports,
            tsupports,
            mutual_groups(tsupports),
            scene.tolerances,
            fix_rule,
        )

    def overlaps(self, a: Block, b: Block) -> bool:
        return contact(a.corners(), b.corners()).gap < -self.tol.contact

    def conflicts(self) -> set[tuple[int, int]]:
        """``World.conflicts``: z at its initial pose overlaps obj's target outline."""
        b, g = self.blocks, self.goals
        return {
            (i, j)
            for i, z in enumerate(self.names)
            for j, o in enumerate(self.names)
            if i != j and self.overlaps(b[z], g[o])
        }

    def rigid_lands(self) -> set[tuple[int, int]]:
        """``World.rigid_lands``: x carried rigidly on obj lands on x's target when obj is."""
        b, g, tol = self.blocks, self.goals, self.tol
        lands = set()
        for i, z in enumerate(self.names):
            for j, o in enumerate(self.names):
                if i == j:
                    continue
                turn = g[o].pose.angle - b[o].pose.angle
                for t in (turn, turn + math.pi):
                    moved = _carried_pose(b[z], b[o], g[o], t)
                    if _poses_match(moved, g[z], tol.position, tol.angle):
                        lands.add((i, j))
        return lands

    def rel_conflicts(self) -> set[tuple[int, int]]:
        """``World.rel_conflicts``: z overlaps obj's target place carried back onto the current
        pose of obj's one target support."""
        b, g = self.blocks, self.goals
        out = set()
        for j, o in enumerate(self.names):
            if len(self.tsupports[o]) != 1 or self.tsupports[o][0] == TABLE:
                continue
            base = self.tsupports[o][0]
            turn = b[base].pose.angle - g[base].pose.angle
            # o's target place carried back onto its support's current pose (the upright way).
            place = max(
                (_carried_pose(g[o], g[base], b[base], t) for t in (turn, turn + math.pi)),
                key=lambda x: x.pose.z,
            )
            for i, z in enumerate(self.names):
                if i != j and self.overlaps(b[z], place):
                    out.add((i, j))
        return out

    def relative(self, n: str) -> bool:
        """Whether n is fixed relative to a single block support (the relative rule)."""
        sup = self.tsupports[n]
        return self.fix_rule == "relative" and len(sup) == 1 and sup[0] != TABLE

    def in_place(self, n: str, lands: set[tuple[int, int]]) -> bool:
        """Whether n is at its target pose (relative to its support, if fixed that way)."""
        if set(self.supports[n]) != set(self.tsupports[n]):
            return False
        if self.relative(n):
            return (self.names.index(n), self.names.index(self.tsupports[n][0])) in lands
        return _poses_match(self.blocks[n], self.goals[n], self.tol.position, self.tol.angle)

    def settled(self, n: str, final: set[str]) -> bool:
        """Whether n's supports outside its mutual group are the table or final."""
        return self.relative(n) or all(
            s == TABLE or s in final or s in self.groups[n] for s in self.tsupports[n]
        )


def _final_at_start(sc: _Scenes, lands: set[tuple[int, int]], held: Collection[str]) -> set[str]:
    """Every block in place (pose and supports match, supports in place) and not held: the
    blocks a problem's initial scene has fixed already."""
    final: set[str] = set()
    grew = True
    while grew:
        grew = False
        for n in sc.names:
            group = sc.groups[n]
            if n in final or any(m in held or not sc.in_place(m, lands) for m in group):
                continue
            if all(sc.settled(m, final) for m in group):
                final |= group
                grew = True
    return final


def _check_fixed(
    sc: _Scenes, lands: set[tuple[int, int]], held: Collection[str], fixed: Collection[str]
) -> set[str]:
    """The blocks named fixed, each checked to be in place on supports that are final."""
    final = set(fixed)
    for n in sorted(final):
        if n not in sc.names:
            raise PlanningError(f"fixed: block {n!r} is not in scene {sc.scene_id!r}")
        if n in held:
            raise PlanningError(f"fixed: block {n!r} is held, so it cannot be final")
        if not sc.in_place(n, lands):
            raise PlanningError(f"fixed: block {n!r} is not at its target pose and supports")
        for s in [] if sc.relative(n) else sc.tsupports[n]:
            if s in held:
                raise PlanningError(f"fixed: block {n!r} rests on held block {s!r}")
            if s != TABLE and s not in final:
                raise PlanningError(f"fixed: block {n!r} rests on {s!r}, which is not fixed")
    return final


def world_from_scene(
    scene: Scene,
    target: Scene,
    hands: tuple[str, ...] = HANDS,
    held: Mapping[str, str] | None = None,
    fixed: Collection[str] | None = None,
    problem: int = 0,
    fix_rule: FixRule = "final",
    steady: bool = False,
    steadied: Mapping[str, str] | None = None,
) -> World:
    """The world of re-arranging ``scene`` into ``target``; its ``start`` state reads ``scene``.

    ``held`` maps hand names to the block each holds (blocks resting on a held block ride in that
    hand). ``fixed`` names the blocks already final; each must be at its target pose on its target
    supports. Without ``fixed``, every block in place (pose and supports match, supports in place)
    counts as fixed -- the rule for a problem's initial scene. ``fix_rule``: see
    :mod:`cogmodel.symbolic.rules`. ``steady``: whether the Steady and Release moves are offered;
    ``steadied`` maps hand names to the block each holds still (a hand holds or steadies, not
    both).
    """
    if fix_rule not in FIX_RULES:
        raise PlanningError(f"unknown fix rule {fix_rule!r} (choose from {', '.join(FIX_RULES)})")
    if len(set(hands)) != len(hands) or not hands:
        raise PlanningError(f"hands must be distinct names, got {hands!r}")
    held = dict(held or {})
    steadied = dict(steadied or {})
    sc = _Scenes.read(scene, target, fix_rule)
    _check_held(scene, hands, held)
    _check_held(scene, hands, steadied, "steadied")
    both = sorted(set(held) & set(steadied)) + sorted(set(held.values()) & set(steadied.values()))
    if both:
        raise PlanningError(f"steadied: {', '.join(both)} also in held")
    lands = sc.rigid_lands()
    in_hand = set(held.values())
    if fixed is None:
        final = _final_at_start(sc, lands, in_hand)
    else:
        final = _check_fixed(sc, lands, in_hand, fixed)

    hand_of = {name: hands.index(hand) for hand, name in held.items()}
    steadier = {name: hands.index(hand) for hand, name in steadied.items()}
    start: list[Entry] = []
    for n in sc.names:
        if n in final:
            start.append(Fixed(steadier.get(n)))
        elif n in hand_of:
            start.append(Held(hand_of[n], Status.INITIAL))
        else:
            start.append(Resting(sc.supports[n], Status.INITIAL, steadier.get(n)))
    names = sc.names
    return World(
        problem=problem,
        names=names,
        hands=tuple(hands),
        target_supports=tuple(sc.tsupports[n] for n in names),
        needs=tuple(
            frozenset(
                names.index(s) for s in sc.tsupports[n] if s != TABLE and s not in sc.groups[n]
            )
            for n in names
        ),
        conflicts=frozenset(sc.conflicts()),
        rigid_lands=frozenset(lands),
        start=tuple(start),
        angles=tuple(sc.blocks[n].pose.angle for n in names),
        target_angles=tuple(sc.goals[n].pose.angle for n in names),
        angle_tolerance=sc.tol.angle,
        fix_rule=fix_rule,
        rel_conflicts=frozenset(sc.rel_conflicts()),
        steady=steady,
    )


def world(
    problem: Problem,
    hands: tuple[str, ...] = HANDS,
    fix_rule: FixRule = "final",
    steady: bool = False,
) -> World:
    """The world of a problem, starting from its initial scene."""
    return world_from_scene(
        problem.initial, problem.target, hands, problem=problem.id, fix_rule=fix_rule, steady=steady
    )
