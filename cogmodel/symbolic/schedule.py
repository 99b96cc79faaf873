"""Integer timestamps for a move sequence, and when two solutions are the same.

The schedule is the as-soon-as-possible schedule of the sequence's ordering constraints, so as
many moves as possible run concurrently. For moves i before j in the sequence:

* strict (t_j > t_i): the same hand; a shared block (obj, a passenger in ``carried``, or a block
  the move disturbs -- one leaning on obj that stays behind); and a
  grasp that frees the place j puts its block in (a grasped block is still there when its grasp
  ends: the other hand cannot put a block on the same top, or into an overlapping target place, at
  the same time). Placing X onto B and then grasping B is strict because X then rides along with
  B (X is in the grasp's ``carried``).
* simultaneous allowed (t_j >= t_i): "enabling" across hands. A block fixed or placed at t may be
  the support of another hand's Fix/Place at the same t (Fig. 3B: Fix(Y, B, handR) and
  Fix(R, Y, handL) both at 2), and a block grasped off B at t does not ride along with another
  hand's Grasp(B) at the same t (Fig. 3B: Grasp(R, handL), Grasp(Y, handR) both at 1).
* otherwise the moves are independent and may happen in either order.

A one-hand solution thus gets one move per timestamp. Two move sequences are the SAME solution
when they give the same schedule, i.e. the same set of (t, move): sequences differing only in the
order of moves that share a timestamp, or in interleavings of independent moves, coincide.

Hands are symmetric for the symbolic layer, so a schedule and its mirror (hands swapped) are the
same solution too. The representative keeps concrete hands: :func:`canonical` renames hands in
order of first use (moves ordered by time, then block name) to ``hands[0]``, ``hands[1]``, ... --
so every one-hand solution uses ``handL``. :func:`mirrored` (or :func:`relabel`) gives the other.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from cogmodel.scene import TABLE
from cogmodel.symbolic.plan import Move, Plan, Step
from cogmodel.symbolic.state import (
    Entry,
    PlanningError,
    World,
    apply_unchecked,
    load,
    occupies,
    why_not,
)


def _frees(w: World, pre: Entry, z: int, later: Move) -> bool:
    """Whether grasping block z (in entry ``pre``) frees the place the later Place/Fix uses."""
    obj = w.index[later.obj]
    if later.kind == "fix":
        return occupies(w, pre, z, obj)
    return later.support != TABLE and later.support in pre[1]


def schedule(w: World, moves: Iterable[Move]) -> Plan:
    """Replay a move sequence from ``w.start`` and give it timestamps (raises if it does not
    apply). The returned plan has concrete hands as in the sequence; see :func:`canonical`."""
    state = w.start
    done: list[tuple[Move, int, frozenset[str], dict[int, Entry], frozenset[str]]] = []
    for move in moves:
        reason = why_not(w, state, move)
        if reason is not None:
            raise PlanningError(f"{move} does not apply: {reason}")
        i = w.index[move.obj]
        pre = {j: state[j] for j in [i, *load(w, state, i)]}
        below = _below(w, state, i) if move.kind == "grasp" else frozenset()
        after, move = apply_unchecked(w, state, move)
        disturbed = {w.names[j] for j in range(len(state)) if state[j] != after[j]}
        blocks = frozenset((move.obj, *move.carried, *disturbed))
        state = after
        t = 1
        for m, t_i, blocks_i, pre_i, below_i in done:
            shared = blocks & blocks_i
            if m.hand == move.hand:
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
            elif move.kind != "grasp" and _supports(w, move) & blocks_i:
                t = max(t, t_i)
        done.append((move, t, blocks, pre, below))
    return _plan(w, [(t, m) for m, t, *_ in done])


def _below(w: World, state, i: int) -> frozenset[str]:
    """The blocks block i rests on, transitively."""
    out: set[str] = set()
    todo = [i]
    while todo:
        e = state[todo.pop()]
        if e[0] != "r":
            continue
        for s in e[1]:
            if s != TABLE and s not in out:
                out.add(s)
                todo.append(w.index[s])
    return frozenset(out)


def _supports(w: World, move: Move) -> frozenset[str]:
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


def mirrored(plan: Plan, hands: tuple[str, str] = ("handL", "handR")) -> Plan:
    """The same plan with the two hands swapped."""
    return relabel(plan, {hands[0]: hands[1], hands[1]: hands[0]}, hands)
