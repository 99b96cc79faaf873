"""Finding solution sets: exact enumeration (the paper's procedure), MCTS (UCT), and BFS.

Enumeration. A depth-first search lists every move sequence of at most L moves that reaches the
goal without repeating a state along the way. Every solution has an even length (each grasp is
ended by exactly one place or fix of the same hand, and the goal holds nothing), so the bound is
raised by two moves at a time -- the same as raising it by one and checking the next parity too.
Following the paper, the bound grows until a round brings no new unique solution (uniqueness as in
:mod:`cogmodel.symbolic.schedule`). A longer sequence never yields a shorter one's schedule, so this
stops at the first length past the shortest solutions at which no solution exists. Such gaps are
real (problem 11 has solutions of 4, 6, 10 and 12 moves, none of 8), so ``patience`` asks for that
many quiet rounds in a row; 1 is the paper's rule and the default. A
:class:`Budget` (search nodes, seconds, longest bound) guards the procedure: when it runs out the
result says so (``complete=False``), gives the last bound that was searched completely, and keeps
every solution found so far.

Symmetry: hands are interchangeable, so the search opens hands in order (a sequence may grasp with
``hands[k]`` only after ``hands[k-1]`` has been used). Each mirror class of solutions still has a
representative, and the plans are returned in canonical form (see ``schedule.canonical``). A
state counts as repeated by :func:`~cogmodel.symbolic.state.symmetric_key`: up to a renaming of the
hands and ignoring what is known of a resting block's exact pose.

MCTS (UCT, as in the paper) grows a tree over move sequences; each iteration selects by UCB1,
expands one move and finishes with a random roll-out (no repeated states, at most
``Budget.max_length`` moves; when a Fix is available it is taken with probability ``fix_bias``,
else the move is uniform over all legal ones -- uniform roll-outs in the "all" set rarely reach
the goal). A roll-out that reaches the goal scores ``1 / makespan`` (plus a
small tie-break for fewer moves) and its schedule joins the solutions found. Seeded; budgeted in
iterations and seconds.
"""

from __future__ import annotations

import math
import random
import time
from collections import deque
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Literal

from cogmodel.scene import TABLE, Problem
from cogmodel.symbolic.names import HANDS, PLAN_SETS, FixRule, PlanSet
from cogmodel.symbolic.plan import Move, Plan
from cogmodel.symbolic.rules import apply_unchecked, legal_moves
from cogmodel.symbolic.sampling import ClassSample, Walker, sample_solutions
from cogmodel.symbolic.schedule import Scheduler, canonical, schedule
from cogmodel.symbolic.state import Held, Resting, State, Status, is_goal, symmetric_key
from cogmodel.symbolic.world import PlanningError, World, world

Method = Literal["enumerate", "mcts", "sampled"]

#: The model's bound on solution length: one Grasp+Place detour past the shortest solution
#: (see :class:`cogmodel.model.variants.PlanSet` for why a bound is needed).
DEFAULT_MAX_EXTRA_MOVES = 2


@dataclass(frozen=True)
class Budget:
    """Limits of one search. ``nodes``: states expanded (enumeration, summed over bounds);
    ``seconds``: wall time; ``max_length``: the longest move sequence considered;
    ``iterations``: MCTS iterations. The node and iteration limits are the deterministic ones
    (the same result on any machine); the time limit is a guard against running away."""

    nodes: int = 300_000
    seconds: float = 600.0
    max_length: int = 24
    iterations: int = 10_000


@dataclass(frozen=True)
class SearchStats:
    """How a search went. ``bound``: the longest sequence length searched completely."""

    method: str
    nodes: int
    bound: int
    complete: bool
    seconds: float
    message: str


@dataclass(frozen=True)
class SolutionSet:
    """The distinct solutions of one problem under one plan set, with the search statistics.

    ``plans`` are sorted by (makespan, number of moves, text) so the order is reproducible.
    """

    problem: int
    plan_set: str
    hands: tuple[str, ...]
    plans: tuple[Plan, ...]
    stats: SearchStats = field(compare=False)
    #: A sampled plan set's walks per class (see :mod:`cogmodel.symbolic.sampling`); empty for
    #: an enumerated or MCTS set.
    sample: tuple[ClassSample, ...] = ()

    @property
    def one_hand(self) -> tuple[Plan, ...]:
        return tuple(p for p in self.plans if p.one_hand)

    @property
    def two_hand(self) -> tuple[Plan, ...]:
        return tuple(p for p in self.plans if not p.one_hand)

    def min_s(self, one_hand: bool) -> int | None:
        """The smallest makespan among the one-hand (or the other) solutions; None if none."""
        s = [p.makespan for p in (self.one_hand if one_hand else self.two_hand)]
        return min(s, default=None)


class _OutOfBudget(Exception):
    pass


def _sorted(plans) -> tuple[Plan, ...]:
    return tuple(sorted(plans, key=lambda p: (p.makespan, len(p.steps), str(p.skeleton()))))


def _key(p: Plan) -> tuple:
    return p.steps


def _canonical_plan(w: World, moves: list[Move]) -> Plan:
    return canonical(schedule(w, moves), w.hands)


#: The moves that may put a hand to use first (the symmetry reduction opens hands in order).
_OPENING = ("grasp", "steady")


def moves_left(w: World, state: State) -> int:
    """A lower bound on the moves from ``state`` to the goal (admissible: never too high).

    A held block needs at least its own Place/Fix (1). A resting block that can only become
    fixed by its own Grasp and Fix needs 2: one on the table (never a passenger), or one put down
    or disturbed since the start (only passengers that rode rigidly since the start land fixed
    with their carrier, :mod:`cogmodel.symbolic.rules`). A fixed block, and a resting passenger
    that may still land fixed with its carrier, count 0. One move changes one block's count by at
    most one (a Grasp 2 -> 1, a Fix 1 -> 0; its passengers count 0 before and after), so the
    bound stays below the true number of moves."""
    n = 0
    for e in state:
        if isinstance(e, Held):
            n += 1
        elif isinstance(e, Resting) and (e.status >= Status.PLACED or TABLE in e.supports):
            n += 2
    return n


class _Graph:
    """The successors of each state, computed once: the searches revisit states very often."""

    def __init__(self, w: World, plan_set: PlanSet) -> None:
        self.w, self.plan_set = w, plan_set
        self._succ: dict[State, list[tuple[Move, State, State, int]]] = {}
        self._left: dict[State, int] = {}

    def left(self, state: State) -> int:
        """:func:`moves_left`, once per state."""
        n = self._left.get(state)
        if n is None:
            n = self._left[state] = moves_left(self.w, state)
        return n

    def successors(self, state: State, opened: int) -> list[tuple[Move, State, State, int]]:
        """(move, next state, its symmetric key, hands opened after it); grasps only by the first
        ``opened`` hands (the symmetry reduction)."""
        succ = self._succ.get(state)
        if succ is None:
            w = self.w
            succ = []
            for move in legal_moves(w, state, self.plan_set):
                nxt, full = apply_unchecked(w, state, move)
                succ.append((full, nxt, symmetric_key(nxt), w.hands.index(move.hand) + 2))
            self._succ[state] = succ
        return [s for s in succ if s[0].kind not in _OPENING or s[3] <= opened + 1]


def enumerate_solutions(
    w: World,
    plan_set: PlanSet,
    budget: Budget,
    patience: int = 1,
    max_extra_moves: int | None = None,
    classes: tuple[bool, ...] | None = None,
) -> tuple[list[Plan], SearchStats]:
    """The paper's procedure: raise the length bound until no new unique solution appears
    (``patience`` rounds in a row without a new one; the paper's reading is 1).

    ``max_extra_moves`` (None: no limit) bounds each class of solutions (one-hand, and using
    more hands) at that many moves past the class's own shortest solution, and ends the
    procedure once the bound passes both: the same rule for every problem (unlike a budget), and
    one-hand plans are never cut because a shorter two-hand plan exists. A class that does not
    exist (one block to move: no two-hand plan) leaves the paper's rule to end the search.
    ``classes`` (default: both, or one-hand only for a one-hand world) are the classes kept."""
    # Long by exception: the bound loop and its depth-first search share the counters and budget.
    if classes is None:
        classes = (True, False) if len(w.hands) > 1 else (True,)
    t0 = time.perf_counter()
    graph = _Graph(w, plan_set)
    nodes = 0
    found: dict[tuple, Plan] = {}
    done_bound = 0

    scheduler = Scheduler(w)

    def dfs(state: State, path: set[State], opened: int, bound: int, depth: int) -> None:
        nonlocal nodes
        nodes += 1
        if nodes > budget.nodes:
            raise _OutOfBudget(f"node budget of {budget.nodes} exhausted")
        if nodes % 2048 == 0 and time.perf_counter() - t0 > budget.seconds:
            raise _OutOfBudget(f"time budget of {budget.seconds:g} s exhausted")
        if is_goal(state):
            plan = canonical(scheduler.plan(), w.hands)
            found.setdefault(_key(plan), plan)
            return
        if depth >= bound:
            return
        for move, nxt, key, opens in graph.successors(state, opened):
            if key in path or depth + 1 + graph.left(nxt) > bound:
                continue
            path.add(key)
            scheduler.push(state, move, nxt)
            dfs(nxt, path, max(opened, opens), bound, depth + 1)
            scheduler.pop()
            path.discard(key)

    bound = 2
    previous = -1
    quiet = 0
    message = ""
    complete = True
    try:
        while True:
            if bound > budget.max_length:
                complete = False
                message = (
                    f"length bound {budget.max_length} reached with new solutions still appearing"
                )
                break
            dfs(w.start, {symmetric_key(w.start)}, 1, bound, 0)
            done_bound = bound
            quiet = quiet + 1 if found and len(found) == previous else 0
            if quiet >= patience:
                message = f"no new unique solution up to length {bound}"
                break
            previous = len(found)
            if found and max_extra_moves is not None:
                shortest = _shortest_by_class(found.values())
                if all(c in shortest for c in classes) and bound + 2 > (
                    max(shortest[c] for c in classes) + max_extra_moves
                ):
                    message = (
                        f"solutions up to {max_extra_moves} moves longer than the shortest of "
                        f"their class ({', '.join(_class_text(shortest))}), as asked"
                    )
                    break
            bound += 2
    except _OutOfBudget as exc:
        complete = False
        message = (
            f"{exc} while searching length {bound}; lengths up to {done_bound} are complete, "
            f"{len(found)} solutions found so far"
        )
    plans = list(found.values())
    if max_extra_moves is not None:
        shortest = _shortest_by_class(plans)
        plans = [
            p
            for p in plans
            if p.one_hand in classes and len(p.steps) <= shortest[p.one_hand] + max_extra_moves
        ]
    stats = SearchStats("enumerate", nodes, done_bound, complete, time.perf_counter() - t0, message)
    return plans, stats


def _enumerate_by_class(
    problem: Problem,
    w: World,
    plan_set: PlanSet,
    budget: Budget,
    patience: int,
    max_extra_moves: int,
    fix_rule: FixRule,
) -> tuple[list[Plan], SearchStats]:
    """Bounded enumeration, one class at a time: one-hand plans in a one-hand world (far fewer
    states, and their own length bound however long they are), then multi-hand plans."""
    one, s1 = enumerate_solutions(
        world(problem, w.hands[:1], fix_rule), plan_set, budget, patience, max_extra_moves
    )
    multi, s2 = enumerate_solutions(
        w, plan_set, budget, patience, max_extra_moves, classes=(False,)
    )
    stats = SearchStats(
        "enumerate",
        s1.nodes + s2.nodes,
        min(s1.bound, s2.bound),
        s1.complete and s2.complete,
        s1.seconds + s2.seconds,
        f"one hand: {s1.message}; more hands: {s2.message}",
    )
    return one + multi, stats


def _shortest_by_class(plans) -> dict[bool, int]:
    """The fewest moves of a one-hand (True) and of a multi-hand (False) solution found."""
    shortest: dict[bool, int] = {}
    for p in plans:
        shortest[p.one_hand] = min(shortest.get(p.one_hand, len(p.steps)), len(p.steps))
    return shortest


def _class_text(shortest: dict[bool, int]) -> list[str]:
    return [f"{'one' if c else 'two'}-hand: {n} moves" for c, n in sorted(shortest.items())]


class _Node:
    __slots__ = ("children", "opened", "state", "untried", "value", "visits")

    def __init__(self, state: State, opened: int, untried: list) -> None:
        self.state = state
        self.opened = opened
        self.untried = untried
        self.children: list[tuple[Move, _Node]] = []
        self.visits = 0
        self.value = 0.0


def mcts_solutions(
    w: World,
    plan_set: PlanSet,
    budget: Budget,
    seed: int = 0,
    exploration: float = 1.0,
    fix_bias: float = 0.5,
) -> tuple[list[Plan], SearchStats]:
    """UCT search; returns every distinct solution met in the tree or in roll-outs."""
    # Long by exception: one iteration's four UCT phases share the path, moves and trail.
    rng = random.Random(seed)
    t0 = time.perf_counter()
    graph = _Graph(w, plan_set)
    found: dict[tuple, Plan] = {}
    nodes = 0

    def options(state: State, opened: int, path: set[State]) -> list:
        return [s for s in graph.successors(state, opened) if s[2] not in path]

    def reward(moves: list[Move]) -> float:
        plan = _canonical_plan(w, moves)
        found.setdefault(_key(plan), plan)
        return 1.0 / plan.makespan + 1e-3 / len(moves)

    start_key = symmetric_key(w.start)
    root = _Node(w.start, 1, options(w.start, 1, {start_key}))
    iterations = 0
    message = f"{budget.iterations} iterations"
    if is_goal(w.start):
        found[()] = Plan(w.problem, ())
    while iterations < budget.iterations and not is_goal(w.start):
        if time.perf_counter() - t0 > budget.seconds:
            message = f"time budget of {budget.seconds:g} s exhausted after {iterations} iterations"
            break
        iterations += 1
        node, path, moves, trail = root, {start_key}, [], [root]
        # Selection: descend by UCB1 while the node is fully expanded.
        while not node.untried and node.children and not is_goal(node.state):
            log_n = math.log(node.visits)
            move, node = max(
                node.children,
                key=lambda c: (
                    c[1].value / c[1].visits + exploration * math.sqrt(log_n / c[1].visits)
                ),
            )
            moves.append(move)
            path.add(symmetric_key(node.state))
            trail.append(node)
        # Expansion: one untried move, chosen at random.
        if node.untried and not is_goal(node.state) and len(moves) < budget.max_length:
            move, state, key, opens = node.untried.pop(rng.randrange(len(node.untried)))
            path.add(key)
            opened = max(node.opened, opens)
            child = _Node(state, opened, [] if is_goal(state) else options(state, opened, path))
            nodes += 1
            node.children.append((move, child))
            moves.append(move)
            node = child
            trail.append(node)
        # Roll-out: random moves without repeated states, a Fix preferred with prob. fix_bias.
        state, opened = node.state, node.opened
        r = 0.0
        while True:
            if is_goal(state):
                r = reward(moves)
                break
            if len(moves) >= budget.max_length:
                break
            opts = options(state, opened, path)
            if not opts:
                break
            fixes = [o for o in opts if o[0].kind == "fix"]
            if fixes and rng.random() < fix_bias:
                opts = fixes
            move, state, key, opens = opts[rng.randrange(len(opts))]
            opened = max(opened, opens)
            path.add(key)
            moves.append(move)
        for n in trail:
            n.visits += 1
            n.value += r
    stats = SearchStats(
        "mcts",
        nodes,
        budget.max_length,
        False,
        time.perf_counter() - t0,
        f"{message}; {len(found)} distinct solutions",
    )
    return list(found.values()), stats


def shortest_length(w: World, plan_set: PlanSet = "all") -> tuple[int, list[Move]] | None:
    """Breadth-first search on plan length: the fewest moves to the goal and one such sequence."""
    graph = _Graph(w, plan_set)
    parent: dict[State, tuple[State, Move] | None] = {w.start: None}
    queue = deque([w.start])
    while queue:
        state = queue.popleft()
        if is_goal(state):
            moves: list[Move] = []
            while parent[state] is not None:
                state, move = parent[state]
                moves.append(move)
            return len(moves), moves[::-1]
        for move, nxt, _, _ in graph.successors(state, len(w.hands)):
            if nxt not in parent:
                parent[nxt] = (state, move)
                queue.append(nxt)
    return None


@lru_cache(maxsize=512)
def solve(
    problem: Problem,
    plan_set: PlanSet = "efficient",
    method: Method = "enumerate",
    hands: tuple[str, ...] = HANDS,
    seed: int = 0,
    budget: Budget = Budget(),
    patience: int = 1,
    fix_rule: FixRule = "final",
    max_extra_moves: int | None = None,
    steady: bool = False,
) -> SolutionSet:
    """The solution set of a problem (cached in memory by the problem's content and settings).

    ``fix_rule``: ``final`` (default; Fix only onto final supports) or ``relative`` (the paper's
    reading of Fig. 3C/D; see :mod:`cogmodel.symbolic.rules`). ``max_extra_moves``: enumeration
    only; see :func:`enumerate_solutions`. ``steady``: offer the Steady and Release moves
    (beyond the paper); steadying needs two hands, so it adds two-hand solutions only."""
    if plan_set not in PLAN_SETS:
        raise PlanningError(f"unknown plan set {plan_set!r} (choose from {', '.join(PLAN_SETS)})")
    w = world(problem, tuple(hands), fix_rule, steady)
    if method == "enumerate":
        if max_extra_moves is not None and len(w.hands) > 1:
            plans, stats = _enumerate_by_class(
                problem, w, plan_set, budget, patience, max_extra_moves, fix_rule
            )
        else:
            plans, stats = enumerate_solutions(w, plan_set, budget, patience, max_extra_moves)
    elif method == "mcts":
        plans, stats = mcts_solutions(w, plan_set, budget, seed)
    elif method == "sampled":
        return _sampled(problem, w, plan_set, budget, seed, fix_rule, max_extra_moves)
    else:
        raise PlanningError(f"unknown search method {method!r} (choose enumerate, mcts or sampled)")
    return SolutionSet(problem.id, plan_set, w.hands, _sorted(plans), stats)


def _sampled(
    problem: Problem,
    w: World,
    plan_set: PlanSet,
    budget: Budget,
    seed: int,
    fix_rule: FixRule,
    max_extra_moves: int | None,
) -> SolutionSet:
    """A sampled plan set (:mod:`cogmodel.symbolic.sampling`): per class, the shortest length
    by iterative deepening, then random walks within it plus ``max_extra_moves``."""
    if max_extra_moves is None:
        raise PlanningError("the sampled plan set needs max_extra_moves (its length bound)")
    t0 = time.perf_counter()
    deadline = t0 + budget.seconds
    walkers, shortest = [], []
    classes = [(world(problem, w.hands[:1], fix_rule), False)]
    if len(w.hands) > 1:
        classes.append((w, True))
    for cw, two_hand in classes:
        walker = Walker(cw, _Graph(cw, plan_set), budget.max_length, two_hand)
        try:
            n = walker.shortest(deadline)
        except TimeoutError:
            n = None
        if n is not None:
            walker.bound = n + max_extra_moves
            walkers.append(walker)
            shortest.append(f"{'two' if two_hand else 'one'}-hand: {n} moves")
    if walkers:
        found, samples, why, met = sample_solutions(
            walkers, seed, budget.iterations, max(0.0, deadline - time.perf_counter())
        )
    else:
        found, samples, why, met = [], [], "no solution within the length bound", False
    plans = _sorted(found)
    index = {p: k for k, p in enumerate(plans)}
    samples = [
        replace(c, hits=tuple((index[found[i]], v, v2) for i, v, v2 in c.hits)) for c in samples
    ]
    walks = sum(c.walks for c in samples)
    message = f"{walks} walks ({', '.join(shortest)}, +{max_extra_moves}); {why}"
    stats = SearchStats("sampled", walks, 0, met, time.perf_counter() - t0, message)
    return SolutionSet(problem.id, plan_set, w.hands, plans, stats, tuple(samples))
