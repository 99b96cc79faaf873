"""Symbolic states and what they tell: who holds what, what rests on what, what is known of a pose.

A :data:`State` is a tuple with one entry per block (in ``World.names`` order):

* :data:`FIXED` -- at its target pose on its target supports; never grasped again (under the
  ``relative`` Fix rule it may still ride along on its support);
* :class:`Held` ``(hand, status)`` -- held by hand ``World.hands[hand]``; ``status`` keeps what the
  grasped block's status told of its angle (the grasp does not turn it): ``INITIAL``, ``PLACED``
  (its initial angle set upright or lying, where the two differ) or ``UNKNOWN``;
* :class:`Resting` ``(supports, status)`` -- resting, not final, on ``supports`` (``table`` and/or
  block names), with a :class:`Status` saying what is known of its pose.

A fixed or resting block may also be *steadied*: ``steadied`` names the hand (its index) that
holds it still where it is (the Steady move, see :mod:`cogmodel.symbolic.rules`); that hand is
busy until it lets go. Without steadying (``steadied=None``, the default) the entries are those
of the paper's moves.

What a state knows of a block's *angle* follows (:func:`known_angle`): the initial one (``INITIAL``
and ``CARRIED``: a passenger only rides on moves that do not turn it), the initial one turned to
the nearest upright or lying angle (``PLACED``), the target one (fixed), or nothing (``UNKNOWN``).
Entries are named tuples, so states hash and compare equal as the plain tuples they are (a
:class:`Status` compares like its number); entries of different kinds are never equal. The
rules that change states are in :mod:`cogmodel.symbolic.rules`.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import TYPE_CHECKING, NamedTuple

from cogmodel.scene.relations import reduced_angle

if TYPE_CHECKING:
    from cogmodel.symbolic.world import World


class Status(IntEnum):
    """What a state knows of a block's pose (ordered: a larger value knows less)."""

    #: Still at its initial pose (never moved).
    INITIAL = 0
    #: Moved only as a passenger: its pose relative to its supports is the initial one.
    CARRIED = 1
    #: Placed by a hand: "somewhere" on its support, turned upright or lying (a Place sets a block
    #: down the nearest stable way).
    PLACED = 2
    #: Its angle is unknown: disturbed (it lost a support it leaned on or bridged; where it lands
    #: and how it lies is for the physics to say), or set down by a hand since.
    UNKNOWN = 3


class Fixed(NamedTuple):
    """A block at its target pose on its target supports, for good (``steadied``: the hand
    holding it still, if any)."""

    steadied: int | None = None


class Held(NamedTuple):
    """A block in hand ``World.hands[hand]`` (``status``: what is known of its angle)."""

    hand: int
    status: Status


class Resting(NamedTuple):
    """A block resting, not final, on ``supports`` (``table`` and/or block names); ``steadied``:
    the hand holding it still, if any."""

    supports: tuple[str, ...]
    status: Status
    steadied: int | None = None


Entry = Fixed | Held | Resting
State = tuple[Entry, ...]
FIXED = Fixed()


def symmetric_key(state: State) -> tuple:
    """What the search counts as the same state: who rests on what, what is held and what is
    fixed -- the paper's linked list of objects. Which hand holds which block does not matter
    (hands are symmetric), nor how much is known of a resting block's pose (putting a block back
    where it came from is a detour, not progress): a held or fixed block counts by its kind, a
    resting one by its supports, and a steadied one is marked as such."""
    return tuple(_entry_key(e) for e in state)


def _entry_key(e: Entry) -> object:
    key = e.supports if isinstance(e, Resting) else type(e)
    return key if isinstance(e, Held) or e.steadied is None else (key, STEADIED)


#: The mark of a steadied block in :func:`symmetric_key`.
STEADIED = "steadied"


def is_goal(state: State) -> bool:
    """Every block fixed, and no hand still steadying one."""
    return all(isinstance(e, Fixed) and e.steadied is None for e in state)


def held_by(state: State, k: int) -> int | None:
    """Index of the block hand k holds, or None."""
    for i, e in enumerate(state):
        if isinstance(e, Held) and e.hand == k:
            return i
    return None


def steadied_by(state: State, k: int) -> int | None:
    """Index of the block hand k holds still (steadies), or None."""
    for i, e in enumerate(state):
        if not isinstance(e, Held) and e.steadied == k:
            return i
    return None


def hand_free(state: State, k: int) -> bool:
    """Whether hand k neither holds nor steadies a block."""
    return held_by(state, k) is None and steadied_by(state, k) is None


def rests_on(w: World, state: State, j: int) -> tuple[str, ...]:
    """What block j rests on: its target supports if fixed, nothing while held."""
    e = state[j]
    if isinstance(e, Resting):
        return e.supports
    return w.target_supports[j] if isinstance(e, Fixed) else ()


def load(w: World, state: State, i: int) -> list[int]:
    """The passengers of block i: blocks resting only on i or on other passengers, transitively
    (they ride along when i moves)."""
    names = {w.names[i]}
    out: list[int] = []
    grew = True
    while grew:
        grew = False
        for j, e in enumerate(state):
            if (
                not isinstance(e, Held)
                and j not in out
                and j != i
                and all(s in names for s in rests_on(w, state, j))
            ):
                out.append(j)
                names.add(w.names[j])
                grew = True
    return sorted(out)


def in_hands(w: World, state: State) -> set[int]:
    """Blocks that are held or ride on a held block."""
    out = {i for i, e in enumerate(state) if isinstance(e, Held)}
    for i in list(out):
        out.update(load(w, state, i))
    return out


def has_on_top(w: World, state: State, i: int) -> bool:
    """Whether some block rests on block i (a fixed block rests on its target supports)."""
    name = w.names[i]
    return any(name in rests_on(w, state, j) for j in range(len(state)))


def occupies(w: World, entry: Entry, z: int, obj: int) -> bool:
    """Whether block z, in this entry, takes up obj's target place."""
    if not isinstance(entry, Resting):
        return False
    if entry.status == Status.INITIAL:
        return (z, obj) in w.conflicts
    targets = {w.names[s] for s in w.target_blocks[obj]}
    return any(s in targets for s in entry.supports)


def occupies_on_support(w: World, entry: Resting, z: int, obj: int) -> bool:
    """Under the ``relative`` rule: whether block z, resting (in ``entry``) on obj's one target
    support, takes obj's place on it -- a block placed there fills its top; one at its initial
    pose relative to the support only where the two overlap (``World.rel_conflicts``)."""
    return entry.status >= Status.PLACED or (z, obj) in w.rel_conflicts


def final_blocks(w: World, state: State) -> set[int]:
    """Blocks at their target pose for good: fixed, on supports that are final too (under the
    ``final`` rule that is every fixed block; under ``relative`` a fixed block may sit on a
    support that will still move)."""
    final = {i for i, e in enumerate(state) if isinstance(e, Fixed)}
    shrunk = True
    while shrunk:
        shrunk = False
        for i in list(final):
            if not w.needs[i] <= final and w.single_support(i) is not None:
                final.discard(i)
                shrunk = True
    return final


def relative_base(w: World, i: int) -> int | None:
    """The support block i is fixed relative to under the ``relative`` rule (None: the rule is
    ``final``, or i's target is on the table or on several supports)."""
    return w.single_support(i) if w.fix_rule == "relative" else None


def stable_angle(angle: float) -> float:
    """The upright or lying angle nearest to ``angle``: how a Place sets a block down."""
    return round(angle / (math.pi / 2)) * (math.pi / 2)


def fix_angle(w: World, state: State, i: int) -> float | None:
    """The angle block i has once fixed: its target angle, or under the ``relative`` rule its
    target angle relative to its support's wherever that is (None: the support's is unknown)."""
    base = relative_base(w, i)
    if base is None:
        return w.target_angles[i]
    a = known_angle(w, state, base)
    return None if a is None else w.target_angles[i] + a - w.target_angles[base]


def known_angle(w: World, state: State, i: int) -> float | None:
    """Block i's pose angle as far as the state knows it (None: unknown); see the module
    notes."""
    e = state[i]
    if isinstance(e, Fixed):
        return fix_angle(w, state, i)
    if e.status <= Status.CARRIED:
        return w.angles[i]
    return stable_angle(w.angles[i]) if e.status == Status.PLACED else None


def tilted(w: World, angle: float) -> bool:
    """Neither upright nor lying within the angle tolerance."""
    a = abs(reduced_angle(angle))
    return w.angle_tolerance < a < math.pi / 2 - w.angle_tolerance
