"""A sampled plan set: random walks down the enumeration's search tree, for problems too large to
enumerate (six blocks: hundreds of thousands of one-hand solutions at the shortest length alone).

The population is the enumeration's with ``max_extra_moves`` (the model's default): per class
(one hand; more hands), every distinct solution of at most the class's shortest length plus
``max_extra_moves`` moves. A walk starts at the start state and takes, at each node, one child
of the enumeration's depth-first tree uniformly at random (the same children: no repeated state,
hands opened in order, :func:`~cogmodel.symbolic.search.moves_left` within the length bound),
until it reaches the goal or a dead end. A walk with probability q that reaches the goal with
solution p, which m(p) leaves of the tree produce (the interleavings of its moves that schedule
to it, counted exactly by :func:`multiplicity`), carries the value v = 1 / (q m(p)); other walks
carry 0. The mean of v g(p) over n walks is an unbiased estimate of the sum of g over the
class's distinct solutions (Knuth's estimator of a tree's size, with each solution counted
once), for any g: so P(one hand) = S_one / (S_one + S_two) under the sum rule, with S the sum of
survived * exp(-beta cost), is estimated from the walks' solutions once their outcomes are known.
Each distinct solution keeps the mean over walks of v (its weight, what it stands for in the
population) and of v squared, which give the estimate and its Monte-Carlo standard error
(:func:`cogmodel.model.choice.sampled_se`).

Sampling stops when the standard error of P(one hand) at the symbolic proxy cost (the full cost
at its defaults without falls, every plan surviving, beta 1) is below :data:`SE_BOUND`, or before
the walk that would bring a solution past :data:`MAX_PLANS` distinct ones (the ones geometry and
physics will execute), or at the walk budget (``Budget.iterations`` walks per class) or the
time budget; the statistics say which (``SearchStats.complete``: the bound was met). The
standard error of the final prediction is computed again from the real outcomes.
"""

from __future__ import annotations

import math
import random
import time
from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cogmodel.symbolic.plan import Plan
from cogmodel.symbolic.schedule import Scheduler, canonical, mirrored, schedule
from cogmodel.symbolic.state import State, is_goal, symmetric_key
from cogmodel.symbolic.world import World

if TYPE_CHECKING:
    from cogmodel.symbolic.search import _Graph

#: The stated bound on the Monte-Carlo standard error of P(one hand) (symbolic proxy).
SE_BOUND = 0.02
#: At most this many distinct solutions per problem: they are what geometry and physics execute.
MAX_PLANS = 300
#: Walks per class between two checks of the standard error.
BATCH = 100
#: The proxy's surcharge per multi-block move (``FullCost.multi_block``'s default).
PROXY_MULTI_BLOCK = 0.5


@dataclass(frozen=True)
class ClassSample:
    """The walks of one class (``one_hand`` or not) in a sampled plan set.

    ``walks``: how many were drawn; ``hits``: per distinct solution reached (index into the
    solution set's plans), the sum over its walks of v and of v squared, each divided by
    ``walks`` (see the module notes)."""

    one_hand: bool
    walks: int
    hits: tuple[tuple[int, float, float], ...]


class Walker:
    """Random walks and exact multiplicities in one world's enumeration tree of a length bound."""

    def __init__(self, w: World, graph: _Graph, bound: int, two_hand: bool) -> None:
        self.w, self.graph, self.bound, self.two_hand = w, graph, bound, two_hand
        self._m: dict[Plan, int] = {}

    def children(self, state: State, opened: int, path: set, depth: int) -> list:
        return [
            s
            for s in self.graph.successors(state, opened)
            if s[2] not in path and depth + 1 + self.graph.left(s[1]) <= self.bound
        ]

    def shortest(self, deadline: float) -> int | None:
        """The fewest moves of a solution of the class within the bound (None: none).

        Breadth-first over (state, hands opened), each met once (a shortest path never repeats
        a state, so the enumeration's no-repeat rule does not lengthen it), pruned by
        :func:`~cogmodel.symbolic.search.moves_left` under a bound raised by two from the
        start's moves left until a solution turns up: each round sees only the states that
        could lie on a solution that short."""
        w, graph = self.w, self.graph
        for bound in range(graph.left(w.start), self.bound + 1, 2):
            frontier = [(w.start, 1)]
            seen = set(frontier)
            for depth in range(bound + 1):
                later = []
                for state, opened in frontier:
                    if is_goal(state):
                        if not self.two_hand or opened > len(w.hands):
                            return depth
                        continue
                    if time.perf_counter() > deadline:
                        raise TimeoutError
                    for _, nxt, _, opens in graph.successors(state, opened):
                        node = (nxt, max(opened, opens))
                        if node not in seen and depth + 1 + graph.left(nxt) <= bound:
                            seen.add(node)
                            later.append(node)
                frontier = later
        return None

    def walk(self, rng: random.Random) -> tuple[Plan | None, float]:
        """One walk: its canonical solution (None: a dead end, or a one-hand solution in the
        two-hand class) and log(1 / q)."""
        state, opened, path, moves, log_inv_q = (
            self.w.start,
            1,
            {symmetric_key(self.w.start)},
            [],
            0.0,
        )
        while not is_goal(state):
            options = self.children(state, opened, path, len(moves))
            if not options:
                return None, log_inv_q
            log_inv_q += math.log(len(options))
            move, state, key, opens = options[rng.randrange(len(options))]
            opened = max(opened, opens)
            path.add(key)
            moves.append(move)
        plan = canonical(schedule(self.w, moves), self.w.hands)
        if self.two_hand and plan.one_hand:
            return None, log_inv_q
        return plan, log_inv_q

    def multiplicity(self, plan: Plan) -> int:
        """How many leaves of the tree schedule to ``plan``: move orders of its moves (or of its
        mirror's) that the search would take and whose canonical schedule is ``plan``. A move
        gets its timestamp when it is pushed (the schedule is as soon as possible), so an order
        is dropped as soon as one move's timestamp differs from the plan's."""
        if plan not in self._m:
            versions = [plan] if len(self.w.hands) == 1 else [plan, mirrored(plan, self.w.hands)]
            bags = {tuple(sorted((s.t, s.move) for s in p.steps)) for p in versions}
            self._m[plan] = sum(self._count(Counter(bag)) for bag in bags)
        return self._m[plan]

    def _count(self, bag: Counter) -> int:
        """The orders of the timestamped moves in ``bag`` that the tree holds and that schedule
        to exactly those timestamps."""
        w = self.w
        scheduler = Scheduler(w)
        moves = Counter(m for _, m in bag.elements())
        n = 0

        def dfs(state: State, opened: int, path: set, depth: int) -> None:
            nonlocal n
            if is_goal(state):
                n += not moves.total()
                return
            for move, nxt, key, opens in self.children(state, opened, path, depth):
                if moves[move] <= 0:
                    continue
                t = scheduler.push(state, move, nxt)
                if bag[t, move] > 0:
                    bag[t, move] -= 1
                    moves[move] -= 1
                    path.add(key)
                    dfs(nxt, max(opened, opens), path, depth + 1)
                    path.discard(key)
                    moves[move] += 1
                    bag[t, move] += 1
                scheduler.pop()

        dfs(w.start, 1, {symmetric_key(w.start)}, 0)
        return n


def proxy_se(samples: list[tuple[int, dict[Plan, list[float]]]]) -> float:
    """The standard error of P(one hand) at the symbolic proxy cost, from (walks, {solution:
    [sum of v, sum of v squared]}) of the one-hand class and of the other (delta method)."""
    sums, variances = [], []
    for walks, hits in samples:
        if walks < 2:
            return math.inf
        g = {p: math.exp(-(p.makespan + PROXY_MULTI_BLOCK * p.multi_block_moves)) for p in hits}
        mean = sum(v[0] * g[p] for p, v in hits.items()) / walks
        square = sum(v[1] * g[p] ** 2 for p, v in hits.items()) / walks
        sums.append(mean)
        variances.append(max(square - mean**2, 0.0) / (walks - 1))
    return float(delta_se(np.array(sums[0]), np.array(sums[1]), variances[0], variances[1]))


def delta_se(s_one: np.ndarray, s_two: np.ndarray, v_one, v_two) -> np.ndarray:
    """The delta-method standard error of S_one / (S_one + S_two) from independent estimates of
    the two sums and their variances (0 where both sums are 0)."""
    total = s_one + s_two
    with np.errstate(divide="ignore", invalid="ignore"):
        se = np.sqrt(s_two**2 * v_one + s_one**2 * v_two) / total**2
    return np.where(total > 0, se, 0.0)


def sample_solutions(
    walkers: list[Walker], seed: int, walk_budget: int, seconds: float
) -> tuple[list[Plan], list[ClassSample], str, bool]:
    """Walks in each class's tree (``walkers``: one-hand first) in batches of :data:`BATCH`
    until the proxy standard error is below :data:`SE_BOUND` or a budget is reached. Returns the
    distinct solutions, the class samples (indices into those solutions), why it stopped, and
    whether that was the standard error bound."""
    rng = random.Random(seed)
    t0 = time.perf_counter()
    found: dict[Plan, int] = {}
    tallies: list[tuple[list[int], dict[Plan, list[float]]]] = [([0], {}) for _ in walkers]
    capped = False
    while not capped:
        for walker, (walks, hits) in zip(walkers, tallies, strict=True):
            for _ in range(BATCH):
                plan, log_inv_q = walker.walk(rng)
                if plan is not None and plan not in found and len(found) >= MAX_PLANS:
                    capped = True  # this walk's solution could not be executed: stop before it
                    break
                walks[0] += 1
                if plan is None:
                    continue
                found.setdefault(plan, len(found))
                v = math.exp(log_inv_q) / walker.multiplicity(plan)
                tally = hits.setdefault(plan, [0.0, 0.0])
                tally[0] += v
                tally[1] += v * v
            if capped:
                break
        se = proxy_se([(walks[0], hits) for walks, hits in tallies]) if len(walkers) == 2 else 0.0
        walked = max(walks[0] for walks, _ in tallies)
        if se < SE_BOUND:
            why, met = f"proxy standard error {se:.4f} below {SE_BOUND}", True
        elif capped:
            why, met = f"{MAX_PLANS} distinct solutions reached (proxy SE {se:.4f})", False
        elif walked >= walk_budget:
            why, met = f"walk budget of {walk_budget} per class reached (proxy SE {se:.4f})", False
        elif time.perf_counter() - t0 > seconds:
            why, met = f"time budget of {seconds:g} s reached (proxy SE {se:.4f})", False
        else:
            continue
        break
    samples = [
        ClassSample(
            not walker.two_hand,
            walks[0],
            tuple((found[p], v[0] / walks[0], v[1] / walks[0]) for p, v in hits.items()),
        )
        for walker, (walks, hits) in zip(walkers, tallies, strict=True)
    ]
    return list(found), samples, f"{why}; {len(found)} distinct solutions", met
