"""The symbolic world: states, moves and their preconditions (the "Symbolic plans" section).

A :class:`World` holds what never changes while a problem is solved: the blocks, the hands, the
initial and target support relations (read off the metric scenes by
:func:`cogmodel.scene.relations`) and a few metric facts precomputed from the poses. A
:data:`State` is a tuple with one entry per block (in ``World.names`` order):

* ``("f",)`` -- fixed: at its target pose on its target supports; never grasped again (under the
  ``relative`` rule below it may still ride along on its support);
* ``("h", k, status)`` -- held by hand ``World.hands[k]``; ``status`` keeps what the grasped
  block's status told of its angle (the grasp does not turn it): 0 = its initial angle, 2 = that
  angle set upright or lying (where the two differ), 3 = unknown;
* ``("r", supports, status)`` -- resting, not final, on ``supports`` (``table`` and/or block
  names). ``status`` says what is known of its pose: 0 = still at its initial pose (never moved),
  1 = moved only as a passenger (its pose relative to its supports is the initial one),
  2 = placed by a hand (its pose is "somewhere" on its support, turned upright or lying: a Place
  sets a block down the nearest stable way), 3 = its angle is unknown: disturbed (it lost a
  support it leaned on or bridged; where it lands and how it lies is for the physics to say), or
  set down by a hand since (upright or lying, but which is unknown).

What a state knows of a block's *angle* follows (:func:`known_angle`): the initial one (status 0
and 1: a passenger only rides on moves that do not turn it, below), the initial one turned to the
nearest upright or lying angle (status 2), the target one (fixed), or nothing (status 3).

Which hand holds what follows from the entries. Rules (the lead's decisions, see the issue):

* ``Grasp(obj, hand)``: the hand is empty; ``obj`` is neither held, fixed, nor riding on a held
  block. Every block resting only on ``obj`` (transitively: on obj or on its passengers) rides
  along: the move is a multi-block move and ``Move.carried`` lists the passengers. A block that
  rests partly on a moving block and partly on something staying (leaning on it, a bridge over
  it) does not ride along: it keeps its other supports and is *disturbed* (status 3, pose
  unknown) -- it may fall, which the physics layer judges (the paper's recoverable falls), and the
  plan moves it later. Two blocks leaning on each other can thus be grasped one by each hand.
* ``Place(obj, support, hand)``: a non-final placement on the table or on a block that is not held,
  not riding on a held block, has a clear top (nothing rests on it) and is known to be upright or
  lying: the upper face of a tilted block is an edge or the end face it leans with (problem 10,
  B leaning on R), and no block stays on it. A disturbed block (angle unknown) is not ruled out:
  the physics layer sees where it comes to rest, and the state rebuilt from there knows.
* ``Fix(obj, support, hand)``: the final placement at the target pose. Allowed when every target
  support is the table or a fixed block (except partners in a support cycle, such as two blocks
  leaning on each other: see :attr:`World.needs`) and the target place is free (below).
  ``support`` is the first block among the target supports (the block leaned on, one pier of a
  bridge), else ``table``. Passengers that rode rigidly on ``obj`` since the start and thereby
  arrive at their own target pose (a whole tower moved at once) become fixed with it.
* Passengers do not turn. A Fix or Place that carries passengers must not turn ``obj`` by more
  than the angle tolerance (modulo a half turn: a box turned half a revolution looks the same),
  unless -- for a Fix -- every passenger thereby lands at its own target pose: otherwise the
  passengers would turn with ``obj`` into a neighbour, the table, or off it (problem 34: Y lying
  -> upright with R on it). A Place turns a tilted block to the nearest stable angle, so a tilted
  block carries nothing onto a Place. Where the state does not know ``obj``'s angle (it was
  disturbed), neither move may carry passengers: conservatively, the turn may be a quarter
  (problem 8: R knocked over by Grasp(B) lies, its target is upright).
* The ``relative`` Fix rule (``fix_rule="relative"``) reads the paper literally instead: its
  world is a linked list of objects placed relative to their parents, and Fig. 3C/D fix R onto Y
  while Y is still to be moved (then carry R along with Y). Under it, a block whose only target
  support is a block S may be fixed onto S wherever S is, as long as no hand holds S and the place
  on S is free; the fixed block then rides along when S moves, and is never grasped again. A
  block already at its target pose relative to such a support counts as fixed from the start.
  Targets on the table or on several supports (leaning, bridges) still need final supports.
* Free places. The table has the designated spots and free area beside them; a non-final
  placement on the table goes to a parking place in that free area, which never overlaps a target
  place and always has room (so all parked table positions are one symbolic place). A target place
  is occupied by a block still at its initial pose whose outline overlaps the target outline
  (metric test, :attr:`World.conflicts`), and by any non-final moved block resting on one of the
  target's block supports (a block placed "somewhere" on top of a support fills its top). A
  disturbed block left on the table counts as parked: where it really lands is for the physics
  layer to say, and a rebuilt state (:func:`world_from_scene`) then has its true pose.
* A block whose pose and supports already match the target, and whose supports are themselves in
  place, is fixed from the start (problem 1: the blue block never moves).
* Goal: every block fixed.

The physics/model layer can rebuild a state from a settled mid-plan scene with
:func:`world_from_scene` (plus which blocks are held and which are fixed) and replay the rest of a
plan with :func:`applicable` / :func:`apply`.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

from cogmodel.errors import CogmodelError
from cogmodel.scene import TABLE, Block, Problem, Scene, relations
from cogmodel.scene.planar import contact
from cogmodel.scene.relations import reduced_angle
from cogmodel.symbolic.plan import HANDS, Move

PlanSet = Literal["efficient", "all"]
PLAN_SETS: tuple[str, ...] = ("efficient", "all")
FixRule = Literal["final", "relative"]
FIX_RULES: tuple[str, ...] = ("final", "relative")

Entry = tuple
State = tuple[Entry, ...]
FIXED: Entry = ("f",)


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
    target scene; ``angle_tolerance``: the scenes' (see :func:`known_angle`). ``fix_rule`` and
    ``rel_conflicts`` (pairs ``(z, obj)``: z at its initial pose on obj's support overlaps obj's
    target place on that support) serve the ``relative`` Fix rule.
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


def world_from_scene(
    scene: Scene,
    target: Scene,
    hands: tuple[str, ...] = HANDS,
    held: Mapping[str, str] | None = None,
    fixed: Collection[str] | None = None,
    problem: int = 0,
    fix_rule: FixRule = "final",
) -> World:
    """The world of re-arranging ``scene`` into ``target``; its ``start`` state reads ``scene``.

    ``held`` maps hand names to the block each holds (blocks resting on a held block ride in that
    hand). ``fixed`` names the blocks already final; each must be at its target pose on its target
    supports. Without ``fixed``, every block in place (pose and supports match, supports in place)
    counts as fixed -- the rule for a problem's initial scene. ``fix_rule``: see the module notes.
    """
    if fix_rule not in FIX_RULES:
        raise PlanningError(f"unknown fix rule {fix_rule!r} (choose from {', '.join(FIX_RULES)})")
    if len(set(hands)) != len(hands) or not hands:
        raise PlanningError(f"hands must be distinct names, got {hands!r}")
    held = dict(held or {})
    names = scene.names
    tol = scene.tolerances
    rel, trel = relations(scene), relations(target)
    supports = {n: rel.rests_on(n) for n in names}
    _check_target(names, target)
    tsupports = {n: trel.rests_on(n) for n in names}
    groups = mutual_groups(tsupports)
    for hand, name in held.items():
        if hand not in hands:
            raise PlanningError(f"held: unknown hand {hand!r} (hands: {', '.join(hands)})")
        if name not in names:
            raise PlanningError(f"held: block {name!r} is not in scene {scene.id!r}")
    if len(set(held.values())) != len(held):
        raise PlanningError(f"held: a block cannot be in two hands: {held!r}")

    blocks = {n: scene.block(n) for n in names}
    goals = {n: target.block(n) for n in names}
    conflicts, lands, rel_conflicts = set(), set(), set()
    for i, z in enumerate(names):
        for j, o in enumerate(names):
            if i == j:
                continue
            if contact(blocks[z].corners(), goals[o].corners()).gap < -tol.contact:
                conflicts.add((i, j))
            turn = goals[o].pose.angle - blocks[o].pose.angle
            for t in (turn, turn + math.pi):
                moved = _carried_pose(blocks[z], blocks[o], goals[o], t)
                if _poses_match(moved, goals[z], tol.position, tol.angle):
                    lands.add((i, j))
    for j, o in enumerate(names):
        if len(tsupports[o]) != 1 or tsupports[o][0] == TABLE:
            continue
        base = tsupports[o][0]
        turn = blocks[base].pose.angle - goals[base].pose.angle
        # o's target place carried back onto its support's current pose (the upright way).
        place = max(
            (_carried_pose(goals[o], goals[base], blocks[base], t) for t in (turn, turn + math.pi)),
            key=lambda b: b.pose.z,
        )
        for i, z in enumerate(names):
            if i != j and contact(blocks[z].corners(), place.corners()).gap < -tol.contact:
                rel_conflicts.add((i, j))

    def relative(n: str) -> bool:
        """Whether n is fixed relative to a single block support (the relative rule)."""
        return fix_rule == "relative" and len(tsupports[n]) == 1 and tsupports[n][0] != TABLE

    def in_place(n: str) -> bool:
        if set(supports[n]) != set(tsupports[n]):
            return False
        if relative(n):
            return (names.index(n), names.index(tsupports[n][0])) in lands
        return _poses_match(blocks[n], goals[n], tol.position, tol.angle)

    def settled(n: str, final: set[str]) -> bool:
        """Whether n's supports outside its mutual group are the table or final."""
        return relative(n) or all(s == TABLE or s in final or s in groups[n] for s in tsupports[n])

    if fixed is None:
        final: set[str] = set()
        grew = True
        while grew:
            grew = False
            for n in names:
                group = groups[n]
                if n in final or any(m in held.values() or not in_place(m) for m in group):
                    continue
                if all(settled(m, final) for m in group):
                    final |= group
                    grew = True
    else:
        final = set(fixed)
        for n in sorted(final):
            if n not in names:
                raise PlanningError(f"fixed: block {n!r} is not in scene {scene.id!r}")
            if n in held.values():
                raise PlanningError(f"fixed: block {n!r} is held, so it cannot be final")
            if not in_place(n):
                raise PlanningError(f"fixed: block {n!r} is not at its target pose and supports")
            for s in [] if relative(n) else tsupports[n]:
                if s in held.values():
                    raise PlanningError(f"fixed: block {n!r} rests on held block {s!r}")
                if s != TABLE and s not in final:
                    raise PlanningError(f"fixed: block {n!r} rests on {s!r}, which is not fixed")

    hand_of = {name: hands.index(hand) for hand, name in held.items()}
    start = []
    for n in names:
        if n in final:
            start.append(FIXED)
        elif n in hand_of:
            start.append(("h", hand_of[n], 0))
        else:
            start.append(("r", supports[n], 0))
    return World(
        problem=problem,
        names=names,
        hands=tuple(hands),
        target_supports=tuple(tsupports[n] for n in names),
        needs=tuple(
            frozenset(names.index(s) for s in tsupports[n] if s != TABLE and s not in groups[n])
            for n in names
        ),
        conflicts=frozenset(conflicts),
        rigid_lands=frozenset(lands),
        start=tuple(start),
        angles=tuple(blocks[n].pose.angle for n in names),
        target_angles=tuple(goals[n].pose.angle for n in names),
        angle_tolerance=tol.angle,
        fix_rule=fix_rule,
        rel_conflicts=frozenset(rel_conflicts),
    )


def world(problem: Problem, hands: tuple[str, ...] = HANDS, fix_rule: FixRule = "final") -> World:
    """The world of a problem, starting from its initial scene."""
    return world_from_scene(
        problem.initial, problem.target, hands, problem=problem.id, fix_rule=fix_rule
    )


def symmetric_key(state: State) -> tuple:
    """What the search counts as the same state: who rests on what, what is held and what is
    fixed -- the paper's linked list of objects. Which hand holds which block does not matter
    (hands are symmetric), nor how much is known of a resting block's pose (putting a block back
    where it came from is a detour, not progress)."""
    return tuple(e[:1] if e[0] == "h" else e[:2] for e in state)


def is_goal(state: State) -> bool:
    return all(e == FIXED for e in state)


def held_by(state: State, k: int) -> int | None:
    """Index of the block hand k holds, or None."""
    for i, e in enumerate(state):
        if e[0] == "h" and e[1] == k:
            return i
    return None


def load(w: World, state: State, i: int) -> list[int]:
    """The passengers of block i: blocks resting only on i or on other passengers, transitively
    (they ride along when i moves)."""
    names = {w.names[i]}
    out: list[int] = []
    grew = True
    while grew:
        grew = False
        for j, e in enumerate(state):
            on = w.target_supports[j] if e == FIXED else e[1]
            if e[0] != "h" and j not in out and j != i and all(s in names for s in on):
                out.append(j)
                names.add(w.names[j])
                grew = True
    return sorted(out)


def _in_hands(w: World, state: State) -> set[int]:
    """Blocks that are held or ride on a held block."""
    out = {i for i, e in enumerate(state) if e[0] == "h"}
    for i in list(out):
        out.update(load(w, state, i))
    return out


def _has_on_top(w: World, state: State, i: int) -> bool:
    """Whether some block rests on block i (a fixed block rests on its target supports)."""
    name = w.names[i]
    return any(
        name in (w.target_supports[j] if e == FIXED else e[1])
        for j, e in enumerate(state)
        if e[0] != "h"
    )


def occupies(w: World, entry: Entry, z: int, obj: int) -> bool:
    """Whether block z, in this entry, takes up obj's target place."""
    if entry[0] != "r":
        return False
    if entry[2] == 0:
        return (z, obj) in w.conflicts
    targets = {w.names[s] for s in w.target_blocks[obj]}
    return any(s in targets for s in entry[1])


def final_blocks(w: World, state: State) -> set[int]:
    """Blocks at their target pose for good: fixed, on supports that are final too (under the
    ``final`` rule that is every fixed block; under ``relative`` a fixed block may sit on a
    support that will still move)."""
    final = {i for i, e in enumerate(state) if e == FIXED}
    shrunk = True
    while shrunk:
        shrunk = False
        for i in list(final):
            if not w.needs[i] <= final and w.single_support(i) is not None:
                final.discard(i)
                shrunk = True
    return final


def _stable(angle: float) -> float:
    """The upright or lying angle nearest to ``angle``: how a Place sets a block down."""
    return round(angle / (math.pi / 2)) * (math.pi / 2)


def _fix_angle(w: World, state: State, i: int) -> float | None:
    """The angle block i has once fixed: its target angle, or under the ``relative`` rule its
    target angle relative to its support's wherever that is (None: the support's is unknown)."""
    base = w.single_support(i) if w.fix_rule == "relative" else None
    if base is None:
        return w.target_angles[i]
    a = known_angle(w, state, base)
    return None if a is None else w.target_angles[i] + a - w.target_angles[base]


def _angle_status(w: World, i: int, status: int) -> int:
    """The part of block i's status that tells its angle (held entries keep only that, so the
    search does not tell apart states that differ in nothing else)."""
    if status <= 1 or (status == 2 and math.isclose(_stable(w.angles[i]), w.angles[i])):
        return 0
    return status


def known_angle(w: World, state: State, i: int) -> float | None:
    """Block i's pose angle as far as the state knows it (None: unknown); see the module
    notes."""
    e = state[i]
    if e == FIXED:
        return _fix_angle(w, state, i)
    status = e[2]
    if status <= 1:
        return w.angles[i]
    return _stable(w.angles[i]) if status == 2 else None


def _tilted(w: World, angle: float) -> bool:
    """Neither upright nor lying within the angle tolerance."""
    a = abs(reduced_angle(angle))
    return w.angle_tolerance < a < math.pi / 2 - w.angle_tolerance


def _landing(w: World, state: State, i: int, riding: list[int]) -> set[int]:
    """The passengers of i that arrive at their own target pose when i is fixed: those that rode
    rigidly on i since the start and land there (``World.rigid_lands``), and the fixed ones
    (under the ``relative`` rule: at their target pose relative to their support)."""
    rigid = {w.names[i]}
    grew = True
    while grew:
        grew = False
        for j in riding:
            e = state[j]
            if e[0] == "r" and e[2] <= 1 and w.names[j] not in rigid and set(e[1]) & rigid:
                rigid.add(w.names[j])
                grew = True
    return {
        j for j in riding if state[j] == FIXED or (w.names[j] in rigid and (j, i) in w.rigid_lands)
    }


def _turn_blocked(w: World, state: State, i: int, riding: list[int], kind: str) -> str | None:
    """Why fixing or placing block i would turn its passengers with it (None if it would not).

    The turn is taken modulo a half turn (how far the box turns, not the hand); a Fix may turn
    i anyway if every passenger lands at its own target pose."""
    if not riding:
        return None
    name, a = w.names[i], known_angle(w, state, i)
    goal = (None if a is None else _stable(a)) if kind == "place" else _fix_angle(w, state, i)
    if a is not None and goal is not None:
        turn = reduced_angle(goal - a)
        if abs(turn) <= w.angle_tolerance:
            return None
        why = f"{name} turns by {abs(turn):.2f} rad"
    else:
        why = f"{name} was disturbed: how far it turns is unknown"
    stray = sorted(set(riding) - (_landing(w, state, i, riding) if kind == "fix" else set()))
    if not stray:
        return None
    return f"it carries {', '.join(w.names[j] for j in stray)}, which would turn with it ({why})"


def _support_blocked(w: World, state: State, j: int) -> str | None:
    """Why block j's top is no place to put a block down, as far as its known angle goes. A
    disturbed block is not ruled out: it falls, and where it comes to rest is for the physics
    layer to say (a state rebuilt from the settled scene knows its angle)."""
    a = known_angle(w, state, j)
    if a is not None and _tilted(w, a):
        return f"{w.names[j]} is tilted: its top is an edge or an end face"
    return None


def _fix_blocked(w: World, state: State, i: int, riding: list[int]) -> str | None:
    base = w.single_support(i) if w.fix_rule == "relative" else None
    if base is not None:
        reason = _relative_fix_blocked(w, state, i, riding, base)
    else:
        reason = _final_fix_blocked(w, state, i, riding)
    return reason or _turn_blocked(w, state, i, riding, "fix")


def _final_fix_blocked(w: World, state: State, i: int, riding: list[int]) -> str | None:
    final = final_blocks(w, state) if w.fix_rule == "relative" else None
    for s in w.needs[i]:
        if state[s] != FIXED or (final is not None and s not in final):
            return f"its target support {w.names[s]} is not fixed"
    for z, e in enumerate(state):
        if z != i and z not in riding and occupies(w, e, z, i):
            return f"its target place is taken by {w.names[z]}"
    return None


def _relative_fix_blocked(
    w: World, state: State, i: int, riding: list[int], base: int
) -> str | None:
    """The relative rule for a block with one block support: fix it onto that support wherever
    the support is, as long as no hand holds the support and the place on it is free."""
    name = w.names[base]
    if base in _in_hands(w, state):
        return f"its target support {name} is held or rides on a held block"
    absolute = base in final_blocks(w, state)
    for z, e in enumerate(state):
        if z == i or z in riding or e[0] != "r":
            continue
        if name in e[1]:
            if e[2] >= 2 or (z, i) in w.rel_conflicts:
                return f"its target place on {name} is taken by {w.names[z]}"
        elif absolute and occupies(w, e, z, i):
            return f"its target place is taken by {w.names[z]}"
    return None


def why_not(w: World, state: State, move: Move) -> str | None:
    """Why the move does not apply in this state (None if it does). ``carried`` is ignored."""
    if move.hand not in w.hands:
        return f"unknown hand {move.hand!r}"
    if move.obj not in w.index:
        return f"unknown block {move.obj!r}"
    k, i = w.hands.index(move.hand), w.index[move.obj]
    entry = state[i]
    if move.kind == "grasp":
        if held_by(state, k) is not None:
            return f"{move.hand} is not empty"
        if entry == FIXED:
            return f"{move.obj} is fixed"
        if i in _in_hands(w, state):
            return f"{move.obj} is held or rides on a held block"
        return None
    if entry[:2] != ("h", k):
        return f"{move.hand} does not hold {move.obj}"
    if move.kind == "fix":
        if move.support is not None and move.support != w.fix_support(i):
            return f"{move.obj}'s target support is {w.fix_support(i)}, not {move.support}"
        reason = _fix_blocked(w, state, i, load(w, state, i))
        return None if reason is None else f"cannot fix {move.obj}: {reason}"
    if move.kind == "place":
        s = move.support
        if s != TABLE and (s not in w.index or s == move.obj):
            return f"cannot place {move.obj} on {s!r}"
        reason = _turn_blocked(w, state, i, load(w, state, i), "place")
        if reason is not None:
            return f"cannot place {move.obj}: {reason}"
        if s == TABLE:
            return None
        j = w.index[s]
        if j in _in_hands(w, state):
            return f"{s} is held or rides on a held block"
        if _has_on_top(w, state, j):
            return f"{s} does not have a clear top"
        return _support_blocked(w, state, j)
    return f"unknown move kind {move.kind!r}"


def applicable(w: World, state: State, move: Move) -> bool:
    return why_not(w, state, move) is None


def _carried(w: World, state: State, i: int) -> tuple[str, ...]:
    return tuple(sorted(w.names[j] for j in load(w, state, i)))


def apply(w: World, state: State, move: Move) -> tuple[State, Move]:
    """The state after the move, and the move with its ``carried`` passengers filled in."""
    reason = why_not(w, state, move)
    if reason is not None:
        raise PlanningError(f"{move} does not apply: {reason}")
    return apply_unchecked(w, state, move)


def apply_unchecked(w: World, state: State, move: Move) -> tuple[State, Move]:
    """:func:`apply` without the precondition check (for moves from :func:`legal_moves`)."""
    k, i = w.hands.index(move.hand), w.index[move.obj]
    riding = load(w, state, i)
    carried = tuple(sorted(w.names[j] for j in riding))
    new = list(state)
    # Blocks partly resting on the moving ones (leaning on them, bridging onto them) stay behind
    # and lose those supports: they are disturbed, their pose is no longer known.
    moving = {w.names[j] for j in [*riding, i]}
    for j, e in enumerate(state):
        if e[0] == "r" and j not in riding and j != i and moving & set(e[1]):
            new[j] = ("r", tuple(s for s in e[1] if s not in moving), 3)
    if move.kind == "grasp":
        for j in riding:
            if state[j] != FIXED:
                new[j] = ("r", state[j][1], max(state[j][2], 1))
        new[i] = ("h", k, _angle_status(w, i, state[i][2]))
        return tuple(new), Move("grasp", move.obj, move.hand, None, carried)
    if move.kind == "place":
        new[i] = ("r", (move.support,), 2 if state[i][2] <= 2 else 3)
        return tuple(new), Move("place", move.obj, move.hand, move.support, carried)
    new[i] = FIXED
    # Passengers that rode rigidly on obj since the start may land on their own target pose.
    landing = _landing(w, state, i, riding)
    grew = True
    while grew:
        grew = False
        for j in landing:
            e = new[j]
            if (
                e[0] == "r"
                and set(e[1]) == set(w.target_supports[j])
                and all(new[s] == FIXED for s in w.needs[j])
            ):
                new[j] = FIXED
                grew = True
    return tuple(new), Move("fix", move.obj, move.hand, w.fix_support(i), carried)


def legal_moves(
    w: World, state: State, plan_set: PlanSet = "all", hands_open: int | None = None
) -> list[Move]:
    """Every applicable move, with ``carried`` filled in.

    ``plan_set="efficient"`` offers Place(obj, ...) only when Fix(obj, ...) is not available.
    ``hands_open`` (for the search's symmetry reduction) offers grasps only to the first
    ``hands_open`` hands.
    """
    moves: list[Move] = []
    busy = _in_hands(w, state)
    n_hands = len(w.hands) if hands_open is None else min(hands_open, len(w.hands))
    for k, hand in enumerate(w.hands):
        i = held_by(state, k)
        if i is None:
            if k >= n_hands:
                continue
            for j, e in enumerate(state):
                if e[0] == "r" and j not in busy:
                    moves.append(Move("grasp", w.names[j], hand, None, _carried(w, state, j)))
            continue
        riding = load(w, state, i)
        carried = tuple(sorted(w.names[j] for j in riding))
        obj = w.names[i]
        if _fix_blocked(w, state, i, riding) is None:
            moves.append(Move("fix", obj, hand, w.fix_support(i), carried))
            if plan_set == "efficient":
                continue
        if _turn_blocked(w, state, i, riding, "place") is not None:
            continue
        moves.append(Move("place", obj, hand, TABLE, carried))
        for j, e in enumerate(state):
            if (
                j != i
                and j not in busy
                and e[0] != "h"
                and not _has_on_top(w, state, j)
                and _support_blocked(w, state, j) is None
            ):
                moves.append(Move("place", obj, hand, w.names[j], carried))
    return moves
