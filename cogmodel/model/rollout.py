"""Physics along a plan: execute it timestamp by timestamp and check every configuration.

After each timestamp the geometric solution's configuration (blocks in a hand held fixed to it)
is checked for stability. A configuration that falls (unstable, or a block slid or tipped out of
place: see :class:`Check`) is simulated to rest; if the rest of the plan
still works from the settled configuration (the remaining moves apply, one after the other, to
the settled symbolic state, and they reach the target), the fall is *recoverable*: the plan goes
on from the settled scene and later configurations are checked as usual. Otherwise the plan is
discarded, and the reason is recorded.

Plans of one problem share prefixes, so one :class:`Rollouts` per problem memoises geometric
steps and physics checks per node of the plans' prefix tree, in memory and in the disk cache:
each distinct segment and configuration is computed once for all plans, plan sets and variants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from cogmodel.cache import Cache, code_fingerprint, content_key
from cogmodel.errors import CogmodelError
from cogmodel.geometry.motion import (
    GeometrySettings,
    MotionState,
    StepOutcome,
    advance,
    initial_state,
    with_scene,
)
from cogmodel.model.outcome import PlanOutcome
from cogmodel.physics import StabilityResult, StabilitySettings, check_stability
from cogmodel.scene import Problem, Scene
from cogmodel.symbolic.names import FixRule
from cogmodel.symbolic.plan import Move, Plan
from cogmodel.symbolic.schedule import apply_timestamp, mirrored
from cogmodel.symbolic.state import FIXED, held_by, is_goal
from cogmodel.symbolic.world import World, world, world_from_scene

#: "No physics": configurations are not checked (the symbolic variants, or effort alone).
NO_PHYSICS = "none"


@dataclass(frozen=True)
class RolloutSettings:
    """Everything a rollout's result depends on besides the plan and problem (part of the keys).

    ``mirror_if_infeasible``: a plan says which hand does what only up to a mirror image (the
    planner keeps one of each pair), and a person uses whichever assignment the body can do. So
    when the body cannot execute the plan's own assignment, its mirror image (for a one-hand
    plan: the other hand) is executed instead, and the outcome records ``mirrored``.
    """

    stability: StabilitySettings = field(default_factory=StabilitySettings)
    geometry: GeometrySettings = field(default_factory=GeometrySettings)
    mirror_if_infeasible: bool = True


@dataclass(frozen=True)
class Mode:
    """How plans are executed: with or without geometry, checked by which engine (or none)."""

    engine: str = NO_PHYSICS
    geometry: bool = False

    def __post_init__(self) -> None:
        if self.engine != NO_PHYSICS and not self.geometry:
            raise ValueError("a physics check needs the geometric solution's configurations")


def _code() -> str:
    return code_fingerprint(
        "cogmodel.scene", "cogmodel.symbolic", "cogmodel.geometry", "cogmodel.physics"
    )


def rest_of_plan_fails(
    problem: Problem, settled: Scene, plan: Plan, t: int, w: World | None = None
) -> str | None:
    """Why the moves after timestamp ``t`` cannot finish from the settled scene (None if they can).

    The hands and the blocks already fixed are those of the plan replayed symbolically up to
    ``t``; a fixed block knocked out of its target place is a failure, since Fix is final.
    ``w`` is the problem's world, if the caller has it already.
    """
    w = w or world(problem)
    state = w.start
    for k in range(1, t + 1):
        state, reason = apply_timestamp(w, state, plan.at(k))
        if reason is not None:
            raise ValueError(f"problem {problem.id}: the plan does not apply at t={k}: {reason}")
    held = {h: w.names[i] for k, h in enumerate(w.hands) if (i := held_by(state, k)) is not None}
    fixed = [n for n, e in zip(w.names, state, strict=True) if e == FIXED]
    try:
        w2 = world_from_scene(settled, problem.target, w.hands, held, fixed, problem.id, w.fix_rule)
    except CogmodelError as exc:
        return str(exc)
    state = w2.start
    for k in range(t + 1, plan.makespan + 1):
        state, reason = apply_timestamp(w2, state, plan.at(k))
        if reason is not None:
            return f"then at t={k} {reason}"
    return None if is_goal(state) else "the plan ends short of the target"


def displaced(before: Scene, after: Scene, held: frozenset[str]) -> tuple[str, ...]:
    """The free blocks that moved beyond the scene's tolerances (position, angle)."""
    tol = before.tolerances
    out = []
    for b in before.blocks:
        if b.name in held:
            continue
        a = after.block(b.name).pose
        moved = math.hypot(a.x - b.pose.x, a.z - b.pose.z) > tol.position
        if moved or abs(a.angle - b.pose.angle) > tol.angle:
            out.append(b.name)
    return tuple(out)


@dataclass(frozen=True)
class Check:
    """A configuration's physics check, as the rollout reads it.

    The configuration *fell* if the verdict is unstable, or if a free block ended the check away
    from its pose (``moved``): the energy statistic forgives a slow slide or a short tip into a
    neighbour, but the configuration the rest of the plan builds on is gone all the same (problem
    7: a block fixed leaning on air tips 13 degrees onto its neighbour, under the threshold).
    ``state`` is where the plan goes on from: the settled scene if it fell.
    """

    verdict: StabilityResult
    moved: tuple[str, ...]
    state: MotionState

    @property
    def fell(self) -> bool:
        return not self.verdict.stable or bool(self.moved)


#: A node of the prefix tree of plans: (lineage, prefix). ``prefix`` is the moves of timestamps
#: 1..t; ``lineage`` is "" while nothing has fallen along it, else the engine whose settled
#: scenes it continued from. Execution is deterministic, so a node identifies its state.
Node = tuple[str, tuple[tuple[Move, ...], ...]]


class Rollouts:
    """Rollouts of many plans of one problem, sharing every segment and verdict they can.

    Geometric steps are memoised per node (so plans with a common prefix, in every mode and plan
    set, share their motion), stability verdicts per (node, engine); both also go to the disk
    cache under the problem's content hash, the node and the settings.
    """

    def __init__(self, problem: Problem, cache: Cache, settings: RolloutSettings) -> None:
        self.problem = problem
        self.cache = cache
        self.settings = settings
        self._worlds: dict[str, World] = {}
        self._base = content_key("rollout", (problem, settings), _code())
        self._steps: dict[Node, StepOutcome] = {}
        self._checks: dict[tuple[Node, str], Check] = {}
        self._outcomes: dict[tuple[Plan, Mode, str], PlanOutcome] = {}

    def outcome(self, plan: Plan, mode: Mode, fix_rule: FixRule = "final") -> PlanOutcome:
        """What happens to ``plan`` when executed in ``mode``.

        ``fix_rule`` is the planner's (it decides whether a fall leaves the rest of the plan
        applicable).
        """
        key = (plan, mode, fix_rule)
        if key not in self._outcomes:
            if fix_rule not in self._worlds:
                self._worlds[fix_rule] = world(self.problem, fix_rule=fix_rule)
            w = self._worlds[fix_rule]
            out = self._run(plan, mode, w)
            if out.failure == "geometry" and self.settings.mirror_if_infeasible:
                other = self._run(mirrored(plan), mode, w)
                if other.failure == "geometry":
                    out = replace(out, reason=f"{out.reason}; mirrored: {other.reason}")
                else:
                    out = replace(other, plan=plan, mirrored=True)
            self._outcomes[key] = out
        return self._outcomes[key]

    def _run(self, plan: Plan, mode: Mode, w: World) -> PlanOutcome:
        if not mode.geometry:
            return PlanOutcome(plan, mode.engine, survived=True)
        state = initial_state(self.problem)
        falls: list[int] = []
        effort = 0.0
        lineage = ""
        prefix: tuple[tuple[Move, ...], ...] = ()
        for t in range(1, plan.makespan + 1):
            prefix += (plan.at(t),)
            node = (lineage, prefix)
            step = self._advance(node, state)
            if not step.feasible:
                reason = f"t={t}: {step.reason}"
                return PlanOutcome(plan, mode.engine, False, tuple(falls), None, reason, "geometry")
            effort += step.effort
            state = step.state
            if mode.engine == NO_PHYSICS:
                continue
            check = self._check(node, state, mode.engine)
            if not check.fell:
                continue
            failure = rest_of_plan_fails(self.problem, check.state.scene, plan, t, w)
            if failure is not None:
                reason = f"t={t}: fell, {failure}"
                return PlanOutcome(plan, mode.engine, False, tuple(falls), None, reason, "fall")
            falls.append(t)
            state, lineage = check.state, mode.engine
        return PlanOutcome(plan, mode.engine, True, tuple(falls), effort)

    def _key(self, kind: str, node: Node, *extra: object) -> str:
        return content_key(kind, (self._base, node, *extra))

    def _advance(self, node: Node, state: MotionState) -> StepOutcome:
        """The geometric step into ``node`` from ``state``, the state of the node's parent."""
        if node not in self._steps:
            moves = node[1][-1]
            # The trajectory itself is not kept: only its end state and effort matter here.
            self._steps[node] = self.cache.get_or_compute_key(
                self._key("geometry-step", node),
                lambda: replace(
                    advance(state, moves, self.problem, self.settings.geometry), segment=None
                ),
            )
        return self._steps[node]

    def _check(self, node: Node, state: MotionState, engine: str) -> Check:
        """The physics check of the node's configuration (memoised and cached)."""
        if (node, engine) not in self._checks:

            def run() -> Check:
                verdict = check_stability(
                    state.scene,
                    engine=engine,
                    held=state.held,
                    settle=True,
                    settings=self.settings.stability,
                )
                moved = displaced(state.scene, verdict.final_scene(state.scene), state.held)
                if verdict.stable and not moved:
                    return Check(verdict, moved, state)
                return Check(verdict, moved, with_scene(state, verdict.final_scene(state.scene)))

            self._checks[node, engine] = self.cache.get_or_compute_key(
                self._key("stability", node, engine), run
            )
        return self._checks[node, engine]
