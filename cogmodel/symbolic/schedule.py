"""Integer timestamps for a move sequence, and when two solutions are the same.

The schedule is the as-soon-as-possible schedule of the sequence's ordering constraints, so as
many moves as possible run concurrently. For moves i before j in the sequence:

* strict (t_j > t_i): the same hand; a shared block (obj, a passenger in ``carried``, or a block
  the move disturbs -- one leaning on obj that stays behind); and a
  grasp that frees the place j puts its block in (a grasped block is still there when its grasp
  ends: the other hand cannot put a block on the same top, or into an overlapping target place, at
  the same time). Placing X onto B and then grasping B is strict because X then rides along with
  B (X is in the grasp's ``carried``). A grasp that disturbs a block D (pulls a pier from under
  bridge D, or the block D leans on) also shakes everything resting on D; a Place/Fix onto a
  shaken block is strict with that grasp in either sequence order: whether the block lands on D
  before or after D is knocked is not the same motion.
* simultaneous allowed (t_j >= t_i): "enabling" across hands. A block fixed or placed at t may be
  the support of another hand's Fix/Place at the same t (Fig. 3B: Fix(Y, B, handR) and
  Fix(R, Y, handL) both at 2), and a block grasped off B at t does not ride along with another
  hand's Grasp(B) at the same t (Fig. 3B: Grasp(R, handL), Grasp(Y, handR) both at 1).
* otherwise the moves are independent and may happen in either order.
* a steady (beyond the paper) brackets the moves made while it holds: every move after
  Steady(obj, h) in the sequence and before its Release(obj, h) is strictly later than the
  Steady, and the Release strictly later than each of them (the hand is on the block before the
  other hand starts, and lets go only once it is done).

A one-hand solution thus gets one move per timestamp. Two move sequences are the SAME solution
when they give the same schedule, i.e. the same set of (t, move): sequences differing only in the
order of moves that share a timestamp, or in interleavings of independent moves, coincide.

Hands are symmetric for the symbolic layer, so a schedule and its mirror (hands swapped) are the
same solution too. The representative keeps concrete hands: :func:`canonical` renames hands in
order of first use (moves ordered by time, then block name) to ``hands[0]``, ``hands[1]``, ... --
so every one-hand solution uses ``handL``. :func:`mirrored` (or :func:`relabel`) gives the other.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from cogmodel.scene import TABLE
from cogmodel.symbolic.names import HANDS
from cogmodel.symbolic.plan import Move, Plan, Step
from cogmodel.symbolic.rules import apply_unchecked, why_not
from cogmodel.symbolic.state import (
    Entry,
    Resting,
    State,
    occupies,
    occupies_on_support,
    relative_base,
    rests_on,
)
from cogmodel.symbolic.world import PlanningError, World


def _frees(w: World, pre: Entry, z: int, later: Move) -> bool:
    """Whether grasping block z (in entry ``pre``) frees the place the later Place/Fix uses."""
    if not isinstance(pre, Resting):
        return False  # a fixed passenger only leaves the top of the block it rides on
    obj = w.index[later.obj]
    if later.kind == "fix":
        base = relative_base(w, obj)
        if base is not None and w.names[base] in pre.supports:
            return occupies_on_support(w, pre, z, obj)
        return occupies(w, pre, z, obj)
    return later.support != TABLE and later.support in pre.supports


class Scheduler:
    """Timestamps a growing move sequence one move at a time; ``push``/``pop`` follow a
    depth-first search, so each solution's schedule costs one step per move."""

    def __init__(self, w: World) -> None:
        self.w = w
        self._done: list[
            tuple[Move, int, frozenset[str], dict[int, Entry], frozenset[str], frozenset[str]]
        ] = []

    def push(self, before: State, move: Move, after: State) -> int:
        """Add a move (``carried`` filled in) taking ``before`` to ``after``; returns its t."""
        w = self.w
        i = w.index[move.obj]
        pre = {j: before[j] for j in [i, *(w.index[c] for c in move.carried)]}
        below = _below(w, before, i) if move.kind == "grasp" else frozenset()
        disturbed = {w.names[j] for j in range(len(before)) if before[j] != after[j]}
        blocks = frozenset((move.obj, *move.carried, *disturbed))
        moving = {move.obj, *move.carried}
        shaken = _shaken(w, after, disturbed - moving)
        supports = _supports(w, move) if move.kind != "grasp" else frozenset()
        t = 1
        for m, t_i, blocks_i, pre_i, below_i, shaken_i in self._done:
            shared = blocks & blocks_i
            if m.hand == move.hand:
                t = max(t, t_i + 1)
            elif supports & shaken_i or (m.kind != "grasp" and _supports(w, m) & shaken):
                # A block put onto one the other hand's grasp knocks (or onto its load).
                t = max(t, t_i + 1)
            elif m.kind == "grasp" and move.kind == "grasp" and move.obj in below_i:
                # Lifting a block off S while the other hand grasps S: S keeps no passenger;
                # if S leaned on the lifted block it is caught, not disturbed.
                t = max(t, t_i if shared <= {move.obj} else t_i + 1)
            elif shared:
                t = max(t, t_i + 1)
            elif m.kind == "grasp":
                if move.kind != "grasp" and any(_frees(w, e, z, move) for z, e in pre_i.items()):
                    t = max(t, t_i + 1)
            elif supports & blocks_i:
                t = max(t, t_i)
        t = max(t, self._bracket(move))
        self._done.append((move, t, blocks, pre, below, shaken))
        return t

    def _bracket(self, move: Move) -> int:
        """The earliest t a steady allows ``move``: after the other hand's open Steady, or (a
        Release) after every move made since its own Steady."""
        since = None
        for k, (m, *_) in enumerate(self._done):
            if m.kind == "steady":
                since = k
            elif m.kind == "release":
                since = None
        if since is None:
            return 1
        if move.kind == "release":
            return max([1, *(t_i + 1 for _, t_i, *_ in self._done[since + 1 :])])
        return self._done[since][1] + 1

    def pop(self) -> None:
        self._done.pop()

    def plan(self) -> Plan:
        """The schedule so far, with concrete hands as in the sequence; see :func:`canonical`."""
        return _plan(self.w, [(t, m) for m, t, *_ in self._done])


def schedule(w: World, moves: Iterable[Move]) -> Plan:
    """Replay a move sequence from ``w.start`` and give it timestamps (raises if it does not
    apply). The returned plan has concrete hands as in the sequence; see :func:`canonical`."""
    state = w.start
    scheduler = Scheduler(w)
    for move in moves:
        reason = why_not(w, state, move)
        if reason is not None:
            raise PlanningError(f"{move} does not apply: {reason}")
        after, full = apply_unchecked(w, state, move)
        scheduler.push(state, full, after)
        state = after
    return scheduler.plan()


def _orders(
    w: World, state: State, moves: tuple[Move, ...]
) -> tuple[list[tuple[tuple[Move, ...], State, bool]], str | None]:
    """Every order in which a timestamp's concurrent moves all apply one at a time from
    ``state`` (concurrent moves can enable each other: Fix(Y, B) before Fix(R, Y) in Fig. 3B):
    (the order, the state after it, whether it is faithful -- reproduces the moves' passengers
    and disturbs no block another move of the timestamp handles, as Grasp(B) off a bridge pier
    before Grasp(pier)), faithful orders first; and why the first order fails."""
    handled = {b for m in moves for b in (m.obj, *m.carried)}
    found: list[tuple[tuple[Move, ...], State, bool]] = []
    first_reason: str | None = None
    for order in itertools.permutations(moves):
        trial, faithful, reason = state, True, None
        for move in order:
            why = why_not(w, trial, move)
            if why is not None:
                reason = f"{move} fails: {why}"
                break
            after, full = apply_unchecked(w, trial, move)
            own = {move.obj, *full.carried}
            changed = {w.names[j] for j in range(len(after)) if after[j] != trial[j]}
            faithful &= full.carried == move.carried and not (changed - own) & handled
            trial = after
        if reason is None:
            found.append((order, trial, faithful))
        else:
            first_reason = first_reason or reason
    return sorted(found, key=lambda f: not f[2]), first_reason  # stable sort


@dataclass(frozen=True)
class Replay:
    """Timestamps executed one move at a time: the moves in the order taken and the state after
    them; or, when no reading applies, no moves, the state replayed from and ``failure`` (t, why)
    where the first reading tried fails."""

    moves: tuple[Move, ...]
    state: State
    failure: tuple[int, str] | None = None


def replay(w: World, state: State, timestamps: Sequence[Iterable[Move]]) -> Replay:
    """A plan's timestamps (``timestamps[0]`` taken as t = 1) executed from ``state`` in a
    reading in which every move applies: the one rule for executing concurrent moves.

    A reading is one order per timestamp (:func:`_orders`, faithful ones first), and the plan
    applies if some reading does, as the planner found it: one order can leave another state
    than the next. Two hands grasping blocks that lean on each other (the schedule lets them,
    each catching the other's block) are, taken one at a time, one held and the other disturbed;
    only the reading that disturbs the block the plan no longer needs at its pose lets a later
    Fix apply. Whether the end is the goal does not depend on the reading (the same Fix moves
    applied). Every reading is tried (a timestamp's moves taken by block, not by hand), so a
    plan and its mirror image (:func:`mirrored`) apply alike."""
    steps = [tuple(sorted(moves, key=lambda m: (m.obj, m.kind))) for moves in timestamps]
    failed: dict[tuple[int, State], tuple[int, str]] = {}

    def walk(k: int, state: State) -> Replay:
        if k == len(steps):
            return Replay((), state)
        if (k, state) not in failed:
            found, reason = _orders(w, state, steps[k])
            failures = [] if found else [(k + 1, str(reason))]
            for order, after, _ in found:
                rest = walk(k + 1, after)
                if rest.failure is None:
                    return Replay(order + rest.moves, rest.state)
                failures.append(rest.failure)
            failed[k, state] = failures[0]
        return Replay((), state, failed[k, state])

    return walk(0, state)


def linearize(w: World, plan: Plan, state: State | None = None) -> list[Move]:
    """A move order that executes the plan one move at a time from ``state`` (default: the
    world's start): :func:`replay`'s reading. Raises if none applies."""
    times = sorted({s.t for s in plan.steps})
    done = replay(w, w.start if state is None else state, [plan.at(t) for t in times])
    if done.failure is not None:
        k, why = done.failure
        raise PlanningError(f"plan step t={times[k - 1]} does not apply in any order: {why}")
    return list(done.moves)


def _below(w: World, state: State, i: int) -> frozenset[str]:
    """The blocks block i rests on, transitively. A fixed block counts as resting on its target
    supports: under the ``relative`` rule it rides along when they are grasped, so grasping one
    of them while block i is still on the fixed block would carry block i too."""
    out: set[str] = set()
    todo = [i]
    while todo:
        for s in rests_on(w, state, todo.pop()):
            if s != TABLE and s not in out:
                out.add(s)
                todo.append(w.index[s])
    return frozenset(out)


def _shaken(w: World, state: State, disturbed: frozenset[str]) -> frozenset[str]:
    """The disturbed blocks and every block resting on them, transitively (in ``state``)."""
    out = set(disturbed)
    grew = bool(out)
    while grew:
        grew = False
        for j in range(len(state)):
            if w.names[j] not in out and out & set(rests_on(w, state, j)):
                out.add(w.names[j])
                grew = True
    return frozenset(out)


def _supports(w: World, move: Move) -> frozenset[str]:
    if move.kind in ("grasp", "steady", "release"):
        return frozenset()
    if move.kind == "fix":
        return frozenset(s for s in w.target_supports[w.index[move.obj]] if s != TABLE)
    return frozenset({move.support} - {TABLE})


def _plan(w: World, steps: list[tuple[int, Move]]) -> Plan:
    order = {h: k for k, h in enumerate(w.hands)}
    ordered = sorted(steps, key=lambda s: (s[0], order[s[1].hand]))
    return Plan(w.problem, tuple(Step(t, m) for t, m in ordered))


def relabel(plan: Plan, mapping: Mapping[str, str], hands: tuple[str, ...]) -> Plan:
    """The plan with hands renamed (``mapping`` old -> new), steps re-sorted by (t, hand)."""
    order = {h: k for k, h in enumerate(hands)}
    steps = [
        Step(
            s.t,
            Move(
                s.move.kind,
                s.move.obj,
                mapping.get(s.move.hand, s.move.hand),
                s.move.support,
                s.move.carried,
            ),
        )
        for s in plan.steps
    ]
    steps.sort(key=lambda s: (s.t, order[s.move.hand]))
    return Plan(plan.problem, tuple(steps))


def canonical(plan: Plan, hands: tuple[str, ...]) -> Plan:
    """The representative of the plan's hand-permutation class (hands renamed by first use)."""
    first: list[str] = []
    for s in sorted(plan.steps, key=lambda s: (s.t, s.move.obj)):
        if s.move.hand not in first:
            first.append(s.move.hand)
    return relabel(plan, dict(zip(first, hands, strict=False)), hands)


def mirrored(plan: Plan, hands: tuple[str, ...] = HANDS) -> Plan:
    """The same plan with the two hands swapped."""
    return relabel(plan, {hands[0]: hands[1], hands[1]: hands[0]}, hands)
