"""Physics along a plan: execute it timestamp by timestamp and check every configuration.

After each timestamp the geometric solution's configuration (blocks in a hand held fixed to it)
is checked for stability. A configuration that falls (unstable, or a block slid or tipped out of
place: see :class:`Check`) is simulated to rest; if the rest of the plan
still works from the settled configuration (the remaining moves apply, one after the other, to
the settled symbolic state, and they reach the target), the fall is *recoverable*: the plan goes
on from the settled scene and later configurations are checked as usual. Otherwise the plan is
discarded, and the reason is recorded.

Probabilistic physics (a :class:`~cogmodel.physics.Perception` in the physics part): each
configuration also gets P(stable) under perceptual noise, the agent's uncertainty about it. What
*happens* stays the unperturbed simulation's: the blocks obey physics as they stand, so whether
a configuration falls, whether the plan recovers and so which plans survive are decided as
above, exactly as without a perception. The noise enters the plan's cost as risk:
:attr:`PlanOutcome.expected_falls` is the sum of 1 - P(stable) over the configurations, which
``FullCost`` charges its ``fall`` weight per unit (at zero noise P(stable) is 1 or 0 with the
deterministic verdict, so the expected falls are the recoverable falls and nothing changes); the
plan's ``p_stable`` is the product of the configurations' P(stable) (independent noise per
configuration). (Dropping plans whose configurations are judged unlikely to stand would drop
configurations that do stand, among them the targets of problems 7, 14 and 17 that the
participants built.)

Lifted loads (``Physics.check_lifts``, beyond the paper): before a timestamp whose Place or Fix
carries a load off, the configuration a moment in is checked too, its load raised by the lift
height off its support (:func:`cogmodel.geometry.lifted`; the loads and any steadied block
held): the moment a support is left alone, which the end of a Grasp, the load still in place,
does not show. It is judged exactly as an end-of-timestamp configuration: its P(stable) joins
the plan's (so its risk is paid in ``FullCost``'s expected falls and lowers ``p_stable``), and
its unperturbed check decides what happens: if it fell, the free blocks settle and the rest of
the plan, from the hands and fixed blocks before the timestamp, must still work, as for any
fall; the plan then goes on from the start of the timestamp with the free blocks where they
came to rest (:attr:`PlanOutcome.lift_falls`). Its verdict is memoised and cached like the
others, keyed by the timestamp's node.

Plans of one problem share prefixes, so one :class:`Rollouts` per problem memoises geometric
steps and physics checks per node of the plans' prefix tree, in memory and in the disk cache:
each distinct segment and configuration is computed once for all plans, plan sets and variants.
Trajectory segments also go to the disk cache by their own content
(:func:`~cogmodel.geometry.trajectory.segment_solver`): plans that reach one state by different
move orders share them, in any process and any run with the same geometry.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

from cogmodel.cache import Cache, code_fingerprint, content_key
from cogmodel.errors import CogmodelError
from cogmodel.geometry.motion import (
    Motion,
    MotionState,
    StepOutcome,
    advance,
    execute,
    initial_state,
    lifted,
    with_scene,
)
from cogmodel.geometry.trajectory import Segment, SegmentSpec, segment_solver
from cogmodel.model.outcome import PlanOutcome
from cogmodel.model.parts import Body, Execution, Physics, PlanSet
from cogmodel.physics import PerceivedStability, StabilityResult, StabilitySettings, displaced
from cogmodel.scene import Problem, Scene
from cogmodel.symbolic.names import FixRule
from cogmodel.symbolic.plan import Move, Plan
from cogmodel.symbolic.schedule import mirrored, replay
from cogmodel.symbolic.state import Fixed, held_by, is_goal, steadied_by
from cogmodel.symbolic.world import World, world, world_from_scene


def rollout_code() -> str:
    """The fingerprint of the code behind a rollout's cached values (steps, checks) and the
    outcomes built from them: a check's meaning is defined here and in the parts, not only in
    the engines, so this module and the parts count too."""
    return code_fingerprint(
        "cogmodel.scene",
        "cogmodel.symbolic",
        "cogmodel.geometry",
        "cogmodel.physics",
        "cogmodel.model.outcome",
        "cogmodel.model.parts",
        "cogmodel.model.rollout",
    )


def rest_of_plan_fails(
    problem: Problem, settled: Scene, plan: Plan, t: int, w: World | None = None
) -> str | None:
    """Why the moves after timestamp ``t`` cannot finish from the settled scene (None if they can).

    The hands (what each holds or steadies) and the blocks already fixed are those of the plan
    replayed symbolically up to ``t``; a fixed block knocked out of its target place is a
    failure, since Fix is final. ``w`` is the problem's world, if the caller has it already.
    """
    w = w or world(problem)
    done = replay(w, w.start, [plan.at(k) for k in range(1, t + 1)])
    if done.failure is not None:
        k, reason = done.failure
        raise ValueError(f"problem {problem.id}: the plan does not apply at t={k}: {reason}")
    state = done.state
    held = {h: w.names[i] for k, h in enumerate(w.hands) if (i := held_by(state, k)) is not None}
    steadied = {
        h: w.names[i] for k, h in enumerate(w.hands) if (i := steadied_by(state, k)) is not None
    }
    fixed = [n for n, e in zip(w.names, state, strict=True) if isinstance(e, Fixed)]
    try:
        w2 = world_from_scene(
            settled,
            problem.target,
            w.hands,
            held,
            fixed,
            problem.id,
            w.fix_rule,
            steadied=steadied,
        )
    except CogmodelError as exc:
        return str(exc)
    rest = replay(w2, w2.start, [plan.at(k) for k in range(t + 1, plan.makespan + 1)])
    if rest.failure is not None:
        k, reason = rest.failure
        return f"then at t={t + k} {reason}"
    return None if is_goal(rest.state) else "the plan ends short of the target"


@dataclass(frozen=True)
class Check:
    """A configuration's physics check, as the rollout reads it.

    Deterministic physics: the configuration *fell* if the verdict is unstable, or if a free
    block ended the check away from its pose (``moved``): the energy statistic forgives a slow
    slide or a short tip into a neighbour, but the configuration the rest of the plan builds on
    is gone all the same (problem 7: a block fixed leaning on air tips 13 degrees onto its
    neighbour, under the threshold). ``perceived``: P(stable) under the physics' perception, if
    it has one (a cost, not a verdict). ``state`` is where the plan goes on from: the settled
    scene if it fell.
    """

    fell: bool
    state: MotionState
    verdict: StabilityResult | None = None
    moved: tuple[str, ...] = ()
    perceived: PerceivedStability | None = None


#: A node of the prefix tree of plans: (lineage, prefix). ``prefix`` is the moves of timestamps
#: 1..t; ``lineage`` is None while nothing has fallen along it, else the physics whose settled
#: scenes it continued from. Execution is deterministic, so a node identifies its state.
Node = tuple[Physics | None, tuple[tuple[Move, ...], ...]]


def assign_hands(own: PlanOutcome, mirror: PlanOutcome, tie: float) -> PlanOutcome:
    """The outcome of the hand assignment the body uses (see :class:`Body`, ``choose_hands``):
    of the plan's own assignment (``own``) and its mirror image (``mirror``, executed as such),
    the one that survives, the cheaper by more than ``tie`` of the own's effort if both do
    (else the own). If neither survives, the own's failure (with the mirror's reason), unless
    only the own failed for geometry: then the mirror's, which got further."""
    efforts = (own.effort, mirror.effort)
    if mirror.survived and (
        not own.survived or mirror.effort < own.effort * (1 - tie)  # type: ignore[operator]
    ):
        chosen = replace(mirror, plan=own.plan, mirrored=True)
    elif own.survived:
        chosen = own
    elif own.failure == "geometry" and mirror.failure != "geometry":
        chosen = replace(mirror, plan=own.plan, mirrored=True)
    else:
        chosen = replace(own, reason=f"{own.reason}; mirrored: {mirror.reason}")
    return replace(chosen, assignment_efforts=efforts)


class Rollouts:
    """Rollouts of many plans of one problem, sharing every segment and verdict they can.

    Geometric steps are memoised per (body, node), so plans with a common prefix share their
    motion in every plan set and physics; stability verdicts per (body, physics, node). Both also
    go to the disk cache under the problem's content hash, the node and the parts. ``physics``
    lists the physics parts the caller will ask about: a configuration's unperturbed verdict,
    and its P(stable) under a perception, is computed once for all the thresholds of physics
    that differ only in their threshold (and, for the verdict, in their perception), each
    threshold's exactly as alone (:func:`~cogmodel.physics.check_thresholds`,
    :func:`~cogmodel.physics.perceived_stabilities`).
    """

    def __init__(self, problem: Problem, cache: Cache, physics: Iterable[Physics] = ()) -> None:
        self.problem = problem
        self.cache = cache
        # the thresholds of ``physics``, by what is shared across them (see _by_threshold)
        self._thresholds: dict[tuple[str, Physics], set[float]] = {}
        for p in physics:
            if p.engine is None:
                continue
            kinds = ("verdict", "perceived") if p.perception is not None else ("verdict",)
            for kind in kinds:
                self._thresholds.setdefault(_alike(kind, p), set()).add(p.stability.threshold)
        self._shared: dict[tuple, dict[float, StabilityResult | PerceivedStability]] = {}
        self._worlds: dict[FixRule, World] = {}
        self._base = content_key("rollout", problem, rollout_code())
        self._solve = segment_solver(cache)
        self._steps: dict[tuple[Body, Node], StepOutcome] = {}
        self._checks: dict[tuple[Body, Physics, Node], Check] = {}
        self._lifts: dict[tuple[Body, Physics, Node], Check] = {}
        self._outcomes: dict[tuple[Plan, PlanSet, Execution], PlanOutcome] = {}

    def outcome(self, plan: Plan, plan_set: PlanSet, execution: Execution) -> PlanOutcome:
        """What happens to ``plan`` (one of ``plan_set``'s) when executed as ``execution`` says.

        The plan set's ``fix_rule`` decides whether a fall leaves the rest of the plan applicable.
        """
        key = (plan, plan_set, execution)
        if key not in self._outcomes:
            fix_rule = plan_set.fix_rule
            if fix_rule not in self._worlds:
                self._worlds[fix_rule] = world(self.problem, fix_rule=fix_rule)
            w = self._worlds[fix_rule]
            out = self._run(plan, execution, w)
            body = execution.body
            if body is not None and body.choose_hands:
                out = assign_hands(out, self._run(mirrored(plan), execution, w), body.hand_tie)
            self._outcomes[key] = out
        return self._outcomes[key]

    def _run(self, plan: Plan, execution: Execution, w: World) -> PlanOutcome:
        physics, body = execution.physics, execution.body
        label = physics.name
        if body is None:
            return PlanOutcome(plan, label, survived=True)
        state = initial_state(self.problem)
        falls: list[int] = []
        lift_falls: list[int] = []
        perceived: list[PerceivedStability] = []
        effort = 0.0
        lineage: Physics | None = None
        prefix: tuple[tuple[Move, ...], ...] = ()

        def outcome(survived: bool, reason: str | None = None, failure=None) -> PlanOutcome:
            return PlanOutcome(
                plan,
                label,
                survived,
                tuple(falls),
                effort if survived else None,
                reason,
                failure,
                perceived=tuple(perceived) if physics.perception is not None else None,
                lift_falls=tuple(lift_falls),
            )

        for t in range(1, plan.makespan + 1):
            prefix += (plan.at(t),)
            node = (lineage, prefix)
            lift = self._check_lift(body, physics, node, state) if physics.check_lifts else None
            if lift is not None:
                if lift.perceived is not None:
                    perceived.append(lift.perceived)
                if lift.fell:
                    failure = rest_of_plan_fails(self.problem, lift.state.scene, plan, t - 1, w)
                    if failure is not None:
                        return outcome(
                            False, f"t={t}: fell as the load was lifted, {failure}", "fall"
                        )
                    lift_falls.append(t)
                    state, lineage = lift.state, physics
                    node = (lineage, prefix)
            step = self._advance(body, node, state)
            if not step.feasible:
                return outcome(False, f"t={t}: {step.reason}", "geometry")
            effort += step.effort
            state = step.state
            if physics.engine is None:
                continue
            check = self._check(body, physics, node, state)
            if check.perceived is not None:
                perceived.append(check.perceived)
            if not check.fell:
                continue
            failure = rest_of_plan_fails(self.problem, check.state.scene, plan, t, w)
            if failure is not None:
                return outcome(False, f"t={t}: fell, {failure}", "fall")
            falls.append(t)
            state, lineage = check.state, physics
        return outcome(True)

    def _key(self, kind: str, *parts: object) -> str:
        return content_key(kind, (self._base, *parts))

    def _advance(self, body: Body, node: Node, state: MotionState) -> StepOutcome:
        """The geometric step into ``node`` from ``state``, the state of the node's parent."""
        if (body, node) not in self._steps:
            moves = node[1][-1]
            # The trajectory itself is not kept: only its end state and effort matter here.
            self._steps[body, node] = self.cache.get_or_compute_key(
                self._key("geometry-step", body.robot, body.geometry, node),
                lambda: replace(
                    advance(state, moves, self.problem, body.geometry, self._solve), segment=None
                ),
            )
        return self._steps[body, node]

    def _check(self, body: Body, physics: Physics, node: Node, state: MotionState) -> Check:
        """The physics check of the node's configuration (memoised and cached). Its verdict
        does not depend on ``check_lifts`` (the node's lineage records what fell before), so
        physics with and without lift checks share it."""
        physics = replace(physics, check_lifts=False)
        if (body, physics, node) not in self._checks:
            self._checks[body, physics, node] = self.cache.get_or_compute_key(
                self._key("stability", body.robot, body.geometry, node, physics),
                lambda: self._judge(physics, state, state),
            )
        return self._checks[body, physics, node]

    def _check_lift(
        self, body: Body, physics: Physics, node: Node, state: MotionState
    ) -> Check | None:
        """The check of the lifted-load configuration a moment into the node's timestamp, from
        ``state``, the state of the node's parent (None if no load is lifted); if it fell,
        its ``state`` is ``state`` with the free blocks settled (memoised and cached)."""
        up = lifted(state, node[1][-1], body.geometry)
        if up is None:
            return None
        if (body, physics, node) not in self._lifts:
            self._lifts[body, physics, node] = self.cache.get_or_compute_key(
                self._key("lift-stability", body.robot, body.geometry, node, physics),
                lambda: self._judge(physics, up, state),
            )
        return self._lifts[body, physics, node]

    def _judge(self, physics: Physics, state: MotionState, resume: MotionState) -> Check:
        """The check of ``state``'s configuration (with its P(stable) if the physics has a
        perception); if it fell, the plan resumes from ``resume`` with the free blocks where
        they settled."""
        scene, held = state.scene, state.held
        perceived = None
        if physics.perception is not None:
            perceived = self._by_threshold("perceived", physics, state)
        verdict = self._by_threshold("verdict", physics, state)
        moved = displaced(scene, verdict.final_scene(scene), held)
        if verdict.stable and not moved:
            return Check(False, resume, verdict, moved, perceived)
        settled = verdict.settled_scene(scene, held)
        return Check(True, with_scene(resume, settled), verdict, moved, perceived)

    def _by_threshold(
        self, kind: str, physics: Physics, state: MotionState
    ) -> StabilityResult | PerceivedStability:
        """The configuration's ``verdict`` (:meth:`Physics.check`) or ``perceived`` P(stable)
        (:meth:`Physics.perceive`) at the physics' threshold, computed at once with the other
        thresholds of the physics alike that the caller listed, each exactly as alone
        (memoised per configuration)."""
        alike = _alike(kind, physics)
        own = physics.stability.threshold
        known = self._shared.setdefault((alike, state.scene, state.held), {})
        if own not in known:
            thresholds = tuple(sorted({own, *self._thresholds.get(alike, ())} - set(known)))
            compute = physics.check_at if kind == "verdict" else physics.perceive
            found = compute(state.scene, state.held, thresholds)
            known.update(zip(thresholds, found, strict=True))
        return known[own]


def _alike(kind: str, physics: Physics) -> tuple[str, Physics]:
    """What a ``verdict`` or a ``perceived`` P(stable) depends on besides the threshold: the
    physics with its threshold set to the default and no lift checks, and for a verdict no
    perception either (a noisy physics' unperturbed verdict is the plain engine's)."""
    stability = replace(physics.stability, threshold=StabilitySettings().threshold)
    perception = physics.perception if kind == "perceived" else None
    return kind, replace(physics, stability=stability, check_lifts=False, perception=perception)


def executed_motion(
    problem: Problem,
    outcome: PlanOutcome,
    execution: Execution,
    solve: Callable[[SegmentSpec], Segment] | None = None,
) -> Motion:
    """The motion behind ``outcome``, as the rollout executed it: the hand assignment it used
    (the mirror image if ``outcome.mirrored``), its body's settings, and the configurations
    that fell settled by its physics before the plan went on (a lifted-load configuration
    that fell at timestamp t: settled at the end of t - 1). A plan executed without geometry
    (the symbolic variants) is drawn on the default :class:`Body`. ``solve``: as for
    :func:`~cogmodel.geometry.motion.advance` (the rollout's segments, if it kept them)."""
    plan = mirrored(outcome.plan) if outcome.mirrored else outcome.plan
    body = execution.body or Body()
    physics = execution.physics

    def settle(t: int, state: MotionState) -> MotionState:
        if t in outcome.falls:
            verdict = physics.check(state.scene, state.held)
            state = with_scene(state, verdict.settled_scene(state.scene, state.held))
        if t + 1 in outcome.lift_falls:
            up = lifted(state, plan.at(t + 1), body.geometry)
            assert up is not None
            verdict = physics.check(up.scene, up.held)
            state = with_scene(state, verdict.settled_scene(up.scene, up.held))
        return state

    return execute(plan, problem, body.geometry, settle, solve)
