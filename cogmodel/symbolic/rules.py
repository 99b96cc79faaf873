"""The move rules: when Grasp, Place and Fix apply (the "Symbolic plans" section), and what they do.

Which hand holds what follows from the state's entries (:mod:`cogmodel.symbolic.state`). Rules
(the lead's decisions, see the issue):

* ``Grasp(obj, hand)``: the hand is empty; ``obj`` is neither held, fixed, nor riding on a held
  block. Every block resting only on ``obj`` (transitively: on obj or on its passengers) rides
  along: the move is a multi-block move and ``Move.carried`` lists the passengers. A block that
  rests partly on a moving block and partly on something staying (leaning on it, a bridge over
  it) does not ride along: it keeps its other supports and is *disturbed* (``Status.UNKNOWN``) --
  it may fall, which the physics layer judges (the paper's recoverable falls), and the plan moves
  it later. Two blocks leaning on each other can thus be grasped one by each hand.
* ``Place(obj, support, hand)``: a non-final placement on the table or on a block that is not held,
  not riding on a held block, has a clear top (nothing rests on it) and is known to be upright or
  lying: the upper face of a tilted block is an edge or the end face it leans with (problem 10,
  B leaning on R), and no block stays on it. A disturbed block (angle unknown) is not ruled out:
  the physics layer sees where it comes to rest, and the state rebuilt from there knows.
* ``Fix(obj, support, hand)``: the final placement at the target pose. Allowed when every target
  support is the table or a fixed block (except partners in a support cycle, such as two blocks
  leaning on each other: see ``World.needs``) and the target place is free (below).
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
  (metric test, ``World.conflicts``), and by any non-final moved block resting on one of the
  target's block supports (a block placed "somewhere" on top of a support fills its top). A
  disturbed block left on the table counts as parked: where it really lands is for the physics
  layer to say, and a rebuilt state (:func:`~cogmodel.symbolic.world.world_from_scene`) then has
  its true pose.
* Steadying (beyond the paper; offered only in a world with ``steady=True``, the plan set's
  ``steady`` option). ``Steady(obj, hand)``: the hand holds ``obj`` still where it is while the
  other hand works, so that taking away or putting down a block that touches ``obj`` cannot
  topple it; ``Release(obj, hand)`` lets go. To bound the branching, and because a steadying
  hand has a reason only while a neighbour of the block is still to be moved, Steady applies when
  (a) every hand is empty (the steady opens a stretch of the other hand's work, it is not
  slipped into the middle of a carry), (b) ``obj`` is fixed or resting (not held, not riding on a
  held block; with all hands empty nothing is), and (c) a block in contact with ``obj`` is still
  to be moved: a resting (not fixed) block that rests on ``obj`` or that ``obj`` rests on (its
  only supports or one of several: leaning, bridging). Release applies when every other hand is
  empty again, so a steady brackets whole Grasp...Place/Fix cycles of the working hand. While a
  block is steadied the steadying hand does nothing else, and the working hand may not grasp the
  steadied block, a block it rests on, or a block it rides on (the hand keeps it in place, so
  its supports stay). Placing or fixing onto a steadied block is allowed (problem 14: hold Y
  while B is moved to Y's middle). The goal holds no steadied block.
* Goal: every block fixed, and no hand steadying.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable

from cogmodel.scene import TABLE
from cogmodel.scene.relations import reduced_angle
from cogmodel.symbolic.names import PlanSet
from cogmodel.symbolic.plan import Move
from cogmodel.symbolic.state import (
    FIXED,
    Fixed,
    Held,
    Resting,
    State,
    Status,
    final_blocks,
    fix_angle,
    hand_free,
    has_on_top,
    held_by,
    in_hands,
    known_angle,
    load,
    occupies,
    occupies_on_support,
    relative_base,
    rests_on,
    stable_angle,
    steadied_by,
    tilted,
)
from cogmodel.symbolic.world import PlanningError, World


def _names(w: World, blocks: Iterable[int]) -> tuple[str, ...]:
    """The blocks' names, sorted (how ``Move.carried`` lists passengers)."""
    return tuple(sorted(w.names[j] for j in blocks))


def _angle_status(w: World, i: int, status: Status) -> Status:
    """The part of block i's status that tells its angle (held entries keep only that, so the
    search does not tell apart states that differ in nothing else)."""
    if status <= Status.CARRIED or (
        status == Status.PLACED and math.isclose(stable_angle(w.angles[i]), w.angles[i])
    ):
        return Status.INITIAL
    return status


def _landing(w: World, state: State, i: int, riding: list[int]) -> set[int]:
    """The passengers of i that arrive at their own target pose when i is fixed: those that rode
    rigidly on i since the start and land there (``World.rigid_lands``), and the fixed ones
    (under the ``relative`` rule: at their target pose relative to their support)."""
    unturned = {
        j: set(e.supports)
        for j in riding
        if isinstance(e := state[j], Resting) and e.status <= Status.CARRIED
    }
    rigid, size = {w.names[i]}, 0
    while len(rigid) > size:  # until no passenger joins: those resting on the rigid ones do
        size = len(rigid)
        rigid |= {w.names[j] for j, on in unturned.items() if on & rigid}
    return {
        j
        for j in riding
        if isinstance(state[j], Fixed) or (w.names[j] in rigid and (j, i) in w.rigid_lands)
    }


def _turn_blocked(w: World, state: State, i: int, riding: list[int], kind: str) -> str | None:
    """Why fixing or placing block i would turn its passengers with it (None if it would not).

    The turn is taken modulo a half turn (how far the box turns, not the hand); a Fix may turn
    i anyway if every passenger lands at its own target pose."""
    if not riding:
        return None
    name, a = w.names[i], known_angle(w, state, i)
    goal = (None if a is None else stable_angle(a)) if kind == "place" else fix_angle(w, state, i)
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


def _support_blocked(w: World, state: State, j: int, busy: Collection[int]) -> str | None:
    """Why block j is no support to place a block on (None if it is one); ``busy``: the blocks
    held or riding on a held block. A disturbed block is not ruled out: it falls, and where it
    comes to rest is for the physics layer to say (a state rebuilt from the settled scene knows
    its angle)."""
    name = w.names[j]
    if j in busy:
        return f"{name} is held or rides on a held block"
    if has_on_top(w, state, j):
        return f"{name} does not have a clear top"
    a = known_angle(w, state, j)
    if a is not None and tilted(w, a):
        return f"{name} is tilted: its top is an edge or an end face"
    return None


def _fix_blocked(w: World, state: State, i: int, riding: list[int]) -> str | None:
    base = relative_base(w, i)
    if base is not None:
        reason = _relative_fix_blocked(w, state, i, riding, base)
    else:
        reason = _final_fix_blocked(w, state, i, riding)
    return reason or _turn_blocked(w, state, i, riding, "fix")


def _final_fix_blocked(w: World, state: State, i: int, riding: list[int]) -> str | None:
    final = final_blocks(w, state) if w.fix_rule == "relative" else None
    for s in w.needs[i]:
        if not isinstance(state[s], Fixed) or (final is not None and s not in final):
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
    if base in in_hands(w, state):
        return f"its target support {name} is held or rides on a held block"
    absolute = base in final_blocks(w, state)
    for z, e in enumerate(state):
        if z == i or z in riding or not isinstance(e, Resting):
            continue
        if name in e.supports:
            if occupies_on_support(w, e, z, i):
                return f"its target place on {name} is taken by {w.names[z]}"
        elif absolute and occupies(w, e, z, i):
            return f"its target place is taken by {w.names[z]}"
    return None


def _others_free(w: World, state: State, k: int) -> bool:
    """Whether every hand but k is empty (holds and steadies nothing)."""
    return all(hand_free(state, h) for h in range(len(w.hands)) if h != k)


def _steady_blocked(w: World, state: State, i: int) -> str | None:
    """Why Steady(block i) does not apply, the hand being free (None if it does)."""
    name = w.names[i]
    if isinstance(state[i], Held) or i in in_hands(w, state):
        return f"{name} is held or rides on a held block"
    if not _others_free(w, state, -1):
        return "a hand is not empty"
    below = set(rests_on(w, state, i))
    for j, e in enumerate(state):
        if j != i and isinstance(e, Resting) and (name in e.supports or w.names[j] in below):
            return None
    return f"no block in contact with {name} is still to be moved"


def _kept_by_steady(w: World, state: State, i: int) -> str | None:
    """Why grasping block i would move a steadied block or take away its support (None if it
    would not)."""
    for j, e in enumerate(state):
        if isinstance(e, Held) or e.steadied is None:
            continue
        name = w.names[j]
        if j == i:
            return f"{name} is steadied"
        if w.names[i] in rests_on(w, state, j) or j in load(w, state, i):
            return f"the steadied {name} rests on it"
    return None


def why_not(w: World, state: State, move: Move) -> str | None:
    """Why the move does not apply in this state (None if it does). ``carried`` is ignored."""
    if move.hand not in w.hands:
        return f"unknown hand {move.hand!r}"
    if move.obj not in w.index:
        return f"unknown block {move.obj!r}"
    k, i = w.hands.index(move.hand), w.index[move.obj]
    entry = state[i]
    if move.kind in ("steady", "release"):
        return _steadying_why_not(w, state, move, k, i)
    if steadied_by(state, k) is not None:
        return f"{move.hand} steadies {w.names[steadied_by(state, k)]}"
    if move.kind == "grasp":
        if held_by(state, k) is not None:
            return f"{move.hand} is not empty"
        if isinstance(entry, Fixed):
            return f"{move.obj} is fixed"
        if i in in_hands(w, state):
            return f"{move.obj} is held or rides on a held block"
        reason = _kept_by_steady(w, state, i)
        return None if reason is None else f"cannot grasp {move.obj}: {reason}"
    if not (isinstance(entry, Held) and entry.hand == k):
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
        return _support_blocked(w, state, w.index[s], in_hands(w, state))
    return f"unknown move kind {move.kind!r}"


def _steadying_why_not(w: World, state: State, move: Move, k: int, i: int) -> str | None:
    if len(w.hands) < 2:
        return "steadying needs a second hand to work"
    if move.kind == "release":
        if steadied_by(state, k) != i:
            return f"{move.hand} does not steady {move.obj}"
        if not _others_free(w, state, k):
            return f"cannot release {move.obj}: the other hand is not empty"
        return None
    if not hand_free(state, k):
        return f"{move.hand} is not empty"
    reason = _steady_blocked(w, state, i)
    return None if reason is None else f"cannot steady {move.obj}: {reason}"


def applicable(w: World, state: State, move: Move) -> bool:
    return why_not(w, state, move) is None


def apply(w: World, state: State, move: Move) -> tuple[State, Move]:
    """The state after the move, and the move with its ``carried`` passengers filled in."""
    reason = why_not(w, state, move)
    if reason is not None:
        raise PlanningError(f"{move} does not apply: {reason}")
    return apply_unchecked(w, state, move)


def apply_unchecked(w: World, state: State, move: Move) -> tuple[State, Move]:
    """:func:`apply` without the precondition check (for moves from :func:`legal_moves`)."""
    k, i = w.hands.index(move.hand), w.index[move.obj]
    new = list(state)
    if move.kind in ("steady", "release"):
        entry = state[i]
        assert not isinstance(entry, Held), "why_not: a held block is not steadied"
        new[i] = entry._replace(steadied=k if move.kind == "steady" else None)
        return tuple(new), Move(move.kind, move.obj, move.hand)
    riding = load(w, state, i)
    carried = _names(w, riding)
    # Blocks partly resting on the moving ones (leaning on them, bridging onto them) stay behind
    # and lose those supports: they are disturbed, their pose is no longer known.
    moving = {w.names[j] for j in [*riding, i]}
    for j, e in enumerate(state):
        if isinstance(e, Resting) and j not in riding and j != i and moving & set(e.supports):
            new[j] = Resting(tuple(s for s in e.supports if s not in moving), Status.UNKNOWN)
    entry = state[i]
    assert not isinstance(entry, Fixed), "why_not: a fixed block is never grasped again"
    if move.kind == "grasp":
        for j in riding:
            e = state[j]
            if isinstance(e, Resting):
                new[j] = Resting(e.supports, max(e.status, Status.CARRIED))
        new[i] = Held(k, _angle_status(w, i, entry.status))
        return tuple(new), Move("grasp", move.obj, move.hand, None, carried)
    if move.kind == "place":
        status = Status.PLACED if entry.status <= Status.PLACED else Status.UNKNOWN
        new[i] = Resting((move.support,), status)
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
                isinstance(e, Resting)
                and set(e.supports) == set(w.target_supports[j])
                and all(isinstance(new[s], Fixed) for s in w.needs[j])
            ):
                new[j] = FIXED
                grew = True
    return tuple(new), Move("fix", move.obj, move.hand, w.fix_support(i), carried)


def legal_moves(
    w: World, state: State, plan_set: PlanSet = "all", hands_open: int | None = None
) -> list[Move]:
    """Every applicable move, with ``carried`` filled in.

    ``plan_set="efficient"`` offers Place(obj, ...) only when Fix(obj, ...) is not available.
    ``hands_open`` (for the search's symmetry reduction) offers grasps (and steadies) only to
    the first ``hands_open`` hands. Steady and Release are offered only if ``w.steady``.
    """
    moves: list[Move] = []
    busy = in_hands(w, state)
    steadying = any(not isinstance(e, Held) and e.steadied is not None for e in state)
    n_hands = len(w.hands) if hands_open is None else min(hands_open, len(w.hands))
    for k, hand in enumerate(w.hands):
        i = held_by(state, k)
        if i is None:
            steadied = steadied_by(state, k)
            if steadied is not None:
                if _others_free(w, state, k):
                    moves.append(Move("release", w.names[steadied], hand))
                continue
            if k >= n_hands:
                continue
            for j, e in enumerate(state):
                if (
                    isinstance(e, Resting)
                    and j not in busy
                    and (not steadying or _kept_by_steady(w, state, j) is None)
                ):
                    moves.append(
                        Move("grasp", w.names[j], hand, None, _names(w, load(w, state, j)))
                    )
            if w.steady and len(w.hands) > 1:
                moves.extend(
                    Move("steady", w.names[j], hand)
                    for j in range(len(state))
                    if _steady_blocked(w, state, j) is None
                )
            continue
        riding = load(w, state, i)
        carried = _names(w, riding)
        obj = w.names[i]
        if _fix_blocked(w, state, i, riding) is None:
            moves.append(Move("fix", obj, hand, w.fix_support(i), carried))
            if plan_set == "efficient":
                continue
        if _turn_blocked(w, state, i, riding, "place") is not None:
            continue
        moves.append(Move("place", obj, hand, TABLE, carried))
        for j in range(len(state)):
            if j != i and _support_blocked(w, state, j, busy) is None:
                moves.append(Move("place", obj, hand, w.names[j], carried))
    return moves
