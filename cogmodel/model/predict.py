"""Predictions for a problem set under many variants, computed once per distinct piece of work.

The work is split by what it depends on: symbolic solutions by (problem, plan set), plan
outcomes by (problem, plan set, :class:`Execution`); variants that share a plan set and an
execution share the outcomes and differ only in how they score and choose, which is cheap.
The symbolic stage runs first, in the calling process; its plans are then cut into tasks by
shared prefix of moves (:func:`plan_tasks`: no task above :data:`MAX_TASK_SHARE` of the work,
so one big problem no longer holds the last worker alone), handed out largest first but with
no two workers on one problem while another problem's task is left (:func:`schedule`; joblib
processes, or a Dask cluster with ``scheduler``), and merged back into the planner's order;
the jobs share the disk cache.

Problems whose plans all fail are kept, with no solutions (P(one) = 0.5, see
:mod:`cogmodel.model.choice`), and counted in :attr:`ModelRun.unsolved`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

import joblib

from cogmodel.cache import Cache, code_fingerprint, content_key
from cogmodel.errors import CogmodelError
from cogmodel.geometry.motion import Motion
from cogmodel.geometry.trajectory import segment_solver
from cogmodel.model.choice import SolutionCosts, VariantPredictions
from cogmodel.model.outcome import PlanOutcome
from cogmodel.model.parts import Execution, PlanSet
from cogmodel.model.rollout import Rollouts, executed_motion, rollout_code
from cogmodel.model.variants import Variant
from cogmodel.scene import Problem
from cogmodel.symbolic.plan import Move, Plan
from cogmodel.symbolic.sampling import ClassSample
from cogmodel.symbolic.search import SearchStats, SolutionSet

#: Outcomes of one problem: keyed by (plan set, execution), in the planner's order of solutions.
ProblemOutcomes = dict[tuple[PlanSet, Execution], tuple[PlanOutcome, ...]]
#: What a problem's job computes: one outcome set per (plan set, execution).
Needs = Sequence[tuple[PlanSet, Execution]]


def _solutions_key(problem: Problem, plan_set: PlanSet) -> str:
    return content_key(
        "solutions", (problem, plan_set), code_fingerprint("cogmodel.scene", "cogmodel.symbolic")
    )


def _outcomes_key(problem: Problem, plan_set: PlanSet, execution: Execution) -> str:
    return content_key("outcomes", (problem, plan_set, execution), rollout_code())


@dataclass(frozen=True)
class ProblemResult:
    """One problem's job: the planner's searches and the outcomes of their plans per execution."""

    searches: dict[PlanSet, SearchStats]
    outcomes: ProblemOutcomes
    #: A sampled plan set's walks (:attr:`SolutionSet.sample`), by plan set; empty otherwise.
    samples: dict[PlanSet, tuple[ClassSample, ...]] = field(default_factory=dict)


# -- scheduling: tasks below the problem level, largest first ---------------------------------
#: No task's estimated work above this share of the run's (one big problem is ~44% of the
#: paper's). Finer tasks cost no measurable extra CPU since :func:`schedule` keeps concurrent
#: workers on different problems, and they shorten the critical path: on problems 2, 7, 15, 23, 26
#: the largest task timed alone took 3.9% of the serial cold CPU at 2% (71 tasks), 5.8% at
#: 2.5%, 13.8% at 5%; paired cold runs gave --jobs 2 speed-ups of 2.09 and 1.71 at 2% (2.07
#: and 2.14 at 2.5%). Under largest first only, 2.5% tasks had cost two workers 59% more CPU.
MAX_TASK_SHARE = 0.02


@dataclass(frozen=True)
class Task:
    """Part of one problem's work: the plans of each plan set that share a prefix of moves.

    Plans with a common prefix share its geometric steps and verdicts, so a task keeps them
    together; ``work`` is the number of distinct prefixes (steps) its plans need.
    """

    problem: Problem
    plans: dict[PlanSet, tuple[Plan, ...]]
    work: int


def plan_nodes(solutions: Mapping[PlanSet, SolutionSet]) -> dict[Plan, tuple[int, ...]]:
    """Each plan's nodes in the prefix tree (its moves up to each timestamp), numbered: plans
    of all plan sets share the numbers of their common prefixes."""
    ids: dict[tuple[tuple[Move, ...], ...], int] = {}
    nodes = {}
    for plan in dict.fromkeys(p for s in solutions.values() for p in s.plans):
        steps = tuple(plan.at(t) for t in range(1, plan.makespan + 1))
        nodes[plan] = tuple(ids.setdefault(steps[:t], len(ids)) for t in range(1, len(steps) + 1))
    return nodes


def tree_size(nodes: Mapping[Plan, tuple[int, ...]]) -> int:
    """Distinct nodes (geometric steps) of the plans numbered by :func:`plan_nodes`."""
    return len({n for ns in nodes.values() for n in ns})


def split_problem(
    problem: Problem,
    solutions: Mapping[PlanSet, SolutionSet],
    nodes: Mapping[Plan, tuple[int, ...]],
    limit: int,
) -> list[Task]:
    """The problem's plans (all plan sets together) cut by prefix until each part's work is at
    most ``limit`` steps (or its plans share their whole length), then neighbouring parts packed
    back together up to ``limit``: as few tasks as the limit allows. Each plan set keeps the
    planner's order within a task."""

    def work(group: list[Plan]) -> int:
        return tree_size({p: nodes[p] for p in group})

    def cut(group: list[Plan], depth: int) -> list[list[Plan]]:
        if work(group) <= limit or all(len(nodes[p]) < depth for p in group):
            return [group]
        parts: dict[int, list[Plan]] = {}
        for p in group:
            parts.setdefault(nodes[p][min(depth, len(nodes[p])) - 1], []).append(p)
        if len(parts) == 1:
            return cut(group, depth + 1)
        return [g for part in parts.values() for g in cut(part, depth + 1)]

    bins: list[list[Plan]] = []
    for group in cut(list(nodes), 1):  # neighbouring prefix groups together, up to the limit
        if bins and work(bins[-1] + group) <= limit:
            bins[-1] += group
        else:
            bins.append(list(group))
    tasks = []
    for group in bins:
        members = set(group)
        plans = {ps: tuple(p for p in s.plans if p in members) for ps, s in solutions.items()}
        tasks.append(Task(problem, plans, work(group)))
    return tasks


def plan_tasks(
    problems: Sequence[Problem],
    solutions: Mapping[tuple[int, PlanSet], SolutionSet],
    max_share: float = MAX_TASK_SHARE,
) -> list[Task]:
    """Every problem's work as tasks of at most ``max_share`` of the total, largest first (a
    big task started last would keep one worker busy while the others idle)."""
    per_problem = {p.id: {ps: s for (i, ps), s in solutions.items() if i == p.id} for p in problems}
    nodes = {i: plan_nodes(sols) for i, sols in per_problem.items()}
    total = sum(tree_size(by_plan) for by_plan in nodes.values())
    limit = max(1, int(max_share * total))
    tasks = [t for p in problems for t in split_problem(p, per_problem[p.id], nodes[p.id], limit)]
    return sorted(tasks, key=lambda t: -t.work)


def schedule(tasks: Sequence[Task], workers: int) -> list[Task]:
    """The order to hand ``tasks`` (largest first) to ``workers`` processes that each take the
    next one when free: as they would run if a task's time were its work, each free worker
    taking the largest task left whose problem no other worker is on, or the largest left when
    every problem left is being worked on.

    Why: two tasks of one problem running at once both solve the segments and steps their
    plans share, since neither has stored them yet (on problems 2, 7, 15, 23 and 26 two workers
    used 1.15-1.51 times the CPU of one); one after the other, the second reads them from the
    disk cache. With one worker this is largest first.
    """
    left = list(tasks)
    free = [0.0] * max(1, workers)  # when each simulated worker is next free
    busy_on: list[int | None] = [None] * len(free)  # the problem each one works on
    order = []
    while left:
        w = free.index(min(free))
        others = {busy_on[k] for k in range(len(free)) if k != w and free[k] > free[w]}
        pick = left.pop(next((i for i, t in enumerate(left) if t.problem.id not in others), 0))
        order.append(pick)
        free[w] += pick.work
        busy_on[w] = pick.problem.id
    return order


#: A task's outcomes: per (plan set, execution), those of its plans, in its order.
TaskOutcomes = dict[tuple[PlanSet, Execution], tuple[PlanOutcome, ...]]


def task_outcomes(
    problem: Problem, needs: Needs, plans: Mapping[PlanSet, tuple[Plan, ...]], cache: Cache
) -> TaskOutcomes:
    """A task's job: the outcomes of its plans for each (plan set, execution) in ``needs``."""
    rollouts = Rollouts(problem, cache, (ex.physics for _, ex in needs))
    return {(ps, ex): tuple(rollouts.outcome(p, ps, ex) for p in plans[ps]) for ps, ex in needs}


def _compute(
    problems: Sequence[Problem],
    needs: Needs,
    cache: Cache,
    n_jobs: int,
    scheduler: str | None,
    progress: Callable[[int, int], None] | None = None,
) -> list[ProblemResult]:
    """The results of ``problems`` (none of them cached): the symbolic stage here (it takes
    under a second and gives the plans), the rollouts as :func:`plan_tasks` in parallel, then
    each problem's outcomes merged back into the planner's order and cached whole.
    ``progress(done, total)`` counts the problems whose every task has finished."""
    solutions = {
        (p.id, ps): cache.get_or_compute_key(_solutions_key(p, ps), lambda p=p, ps=ps: ps.solve(p))
        for p in problems
        for ps in dict.fromkeys(ps for ps, _ in needs)
    }
    tasks = plan_tasks(problems, solutions)
    left = {p.id: 0 for p in problems}
    for t in tasks:
        left[t.problem.id] += 1
    if progress:
        progress(sum(1 for k in left.values() if k == 0), len(problems))
    found: dict[tuple[int, PlanSet, Execution], dict[Plan, PlanOutcome]] = {}
    with ExitStack() as stack:
        if scheduler:
            n = -1  # as many as the cluster has workers
            workers = stack.enter_context(_dask_cluster(scheduler))
        else:
            n = workers = min(joblib.effective_n_jobs(n_jobs), len(tasks))
        tasks = schedule(tasks, workers)
        jobs = (joblib.delayed(_numbered)(i, t, needs, cache) for i, t in enumerate(tasks))
        for i, part in joblib.Parallel(n_jobs=n, return_as="generator_unordered")(jobs):
            task = tasks[i]
            left[task.problem.id] -= 1
            if progress and left[task.problem.id] == 0:
                progress(sum(1 for k in left.values() if k == 0), len(problems))
            for (ps, ex), outs in part.items():
                found.setdefault((task.problem.id, ps, ex), {}).update(
                    zip(task.plans[ps], outs, strict=True)
                )
    results = []
    for p in problems:
        outcomes: ProblemOutcomes = {}
        for ps, ex in needs:
            by_plan = found.get((p.id, ps, ex), {})
            outcomes[ps, ex] = tuple(by_plan[q] for q in solutions[p.id, ps].plans)
            if cache.enabled:
                cache.store(_outcomes_key(p, ps, ex), outcomes[ps, ex])
        searches = {ps: solutions[p.id, ps].stats for ps, _ in needs}
        samples = {ps: solutions[p.id, ps].sample for ps, _ in needs}
        results.append(ProblemResult(searches, outcomes, samples))
    return results


def cached_result(problem: Problem, needs: Needs, cache: Cache) -> ProblemResult | None:
    """The problem's result if every piece of it is in the cache (and sound), else None.

    Checked in the calling process, so a warm run starts no worker at all.
    """
    if not cache.enabled:
        return None
    searches, outcomes, samples = {}, {}, {}
    for ps in dict.fromkeys(ps for ps, _ in needs):
        found, solutions = cache.load(_solutions_key(problem, ps))
        if not found:
            return None
        searches[ps] = solutions.stats
        samples[ps] = solutions.sample
    for ps, ex in needs:
        found, value = cache.load(_outcomes_key(problem, ps, ex))
        if not found:
            return None
        outcomes[ps, ex] = value
    return ProblemResult(searches, outcomes, samples)


@dataclass(frozen=True)
class ModelRun:
    """Everything one run computed: per-plan outcomes and each variant's predictions."""

    problems: tuple[int, ...]
    variants: tuple[Variant, ...]
    outcomes: dict[int, ProblemOutcomes] = field(repr=False)
    predictions: dict[str, VariantPredictions] = field(repr=False)
    #: The planner's search statistics per (problem, plan set).
    searches: dict[tuple[int, PlanSet], SearchStats] = field(repr=False)
    #: The cache the run read and filled (for :meth:`executed_motion`).
    cache: Cache = field(default_factory=Cache, repr=False, compare=False)

    def executed_motion(
        self, problem: Problem, outcome: PlanOutcome, execution: Execution
    ) -> Motion:
        """:func:`~cogmodel.model.rollout.executed_motion`, kept in the run's cache: a report's
        plan drawings would otherwise re-solve their trajectories in every warm run (and cold,
        they read the segments the rollout left there)."""
        key = content_key("motion", (problem, outcome, execution), rollout_code())
        return self.cache.get_or_compute_key(
            key,
            lambda: executed_motion(problem, outcome, execution, segment_solver(self.cache)),
        )

    def variant(self, name: str) -> Variant:
        """The run's variant of that name (every part, every setting it was run with)."""
        for v in self.variants:
            if v.name == name:
                return v
        raise KeyError(f"no variant {name!r} in this run; it has {[v.name for v in self.variants]}")

    @property
    def incomplete_searches(self) -> tuple[tuple[int, PlanSet], ...]:
        """(problem, plan set) whose search ran out of budget: their solution sets are partial."""
        return tuple(k for k, s in self.searches.items() if not s.complete)

    @property
    def unsolved(self) -> dict[str, tuple[int, ...]]:
        """Per variant, the problems with no surviving solution."""
        return {name: vp.unsolved for name, vp in self.predictions.items() if vp.unsolved}


def _solution_costs(
    problem: int,
    variant: Variant,
    outcomes: Sequence[PlanOutcome],
    sample: tuple[ClassSample, ...] = (),
) -> SolutionCosts:
    """The surviving solutions' costs; with a sampled plan set's walks, their weights too."""
    alive = [k for k, o in enumerate(outcomes) if o.survived]
    costs = SolutionCosts(
        problem,
        tuple(outcomes[k].plan.one_hand for k in alive),
        tuple(float(variant.cost(outcomes[k])) for k in alive),
    )
    if not sample:
        return costs
    weight, square = [0.0] * len(outcomes), [0.0] * len(outcomes)
    walks = {True: 0, False: 0}
    for c in sample:
        walks[c.one_hand] = c.walks
        for k, v, v2 in c.hits:
            weight[k] += v
            square[k] += v2
    return replace(
        costs,
        weight=tuple(weight[k] for k in alive),
        weight_sq=tuple(square[k] for k in alive),
        walks=(walks[True], walks[False]),
    )


def run_model(
    problems: Sequence[Problem],
    variants: Sequence[Variant],
    *,
    cache_dir: Path | str | None = None,
    use_cache: bool = True,
    n_jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ModelRun:
    """Compute the outcomes every variant needs and turn them into predictions.

    ``n_jobs`` joblib processes work on problems in parallel; ``scheduler`` (a Dask distributed
    address such as ``tcp://host:8786``) sends the same jobs to that cluster instead.
    ``progress(done, total)`` is called as the problems not in the cache finish (in any order),
    first with ``done = 0``.
    """
    names = [v.name for v in variants]
    if len(set(names)) != len(names):
        raise CogmodelError(f"variant names must be unique, got {names}")
    if not problems:
        raise CogmodelError("no problems to predict")
    cache = Cache(Path(cache_dir), enabled=use_cache) if cache_dir else Cache(enabled=use_cache)
    needs = tuple(dict.fromkeys((v.plan_set, v.execution) for v in variants))
    results = [cached_result(p, needs, cache) for p in problems]
    todo = [p for p, r in zip(problems, results, strict=True) if r is None]
    if todo:
        done = iter(_compute(todo, needs, cache, n_jobs, scheduler, progress))
        results = [r if r is not None else next(done) for r in results]
    outcomes = {p.id: r.outcomes for p, r in zip(problems, results, strict=True)}
    samples = {p.id: r.samples for p, r in zip(problems, results, strict=True)}
    searches = {
        (p.id, w): stats
        for p, r in zip(problems, results, strict=True)
        for w, stats in r.searches.items()
    }
    ids = tuple(p.id for p in problems)
    predictions = {
        v.name: VariantPredictions(
            v.name,
            ids,
            tuple(
                _solution_costs(
                    i, v, outcomes[i][v.plan_set, v.execution], samples[i].get(v.plan_set, ())
                )
                for i in ids
            ),
            v.choice,
            model=v,
            alive=tuple(
                tuple(o for o in outcomes[i][v.plan_set, v.execution] if o.survived) for i in ids
            ),
        )
        for v in variants
    }
    return ModelRun(ids, tuple(variants), outcomes, predictions, searches, cache)


def _numbered(i: int, task: Task, needs: Needs, cache: Cache) -> tuple[int, TaskOutcomes]:
    """A task's outcomes with its number, as the tasks finish in any order."""
    return i, task_outcomes(task.problem, needs, task.plans, cache)


#: How long to wait for a Dask scheduler before giving up with a clear error.
DASK_CONNECT_TIMEOUT = "10s"


@contextmanager
def _dask_cluster(address: str) -> Iterator[int]:
    """Joblib's jobs sent to the Dask cluster at ``address`` while open; gives its worker count."""
    try:
        from dask.distributed import Client
    except ImportError as exc:  # the optional extra is missing
        raise CogmodelError(
            "--scheduler needs dask distributed: pip install 'cogmodel[dask]'"
        ) from exc
    try:
        client = Client(address, timeout=DASK_CONNECT_TIMEOUT)
    except OSError as exc:
        raise CogmodelError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc
    with client, joblib.parallel_config(backend="dask"):
        yield max(1, len(client.scheduler_info()["workers"]))


def predict(
    problems: Sequence[Problem],
    variants: Sequence[Variant],
    *,
    cache_dir: Path | str | None = None,
    n_jobs: int = 1,
    scheduler: str | None = None,
) -> dict[str, VariantPredictions]:
    """Each variant's predictions, by variant name; evaluate them at any beta with ``p_one``."""
    return run_model(
        problems, variants, cache_dir=cache_dir, n_jobs=n_jobs, scheduler=scheduler
    ).predictions
