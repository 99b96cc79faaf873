"""The parts that decide which plans a variant considers and how they are executed.

Plan set (the planner's options), physics (engine and stability statistic) and body (robot and
geometric solver): frozen values that hold all of their settings, so a variant carries
everything its outcomes depend on and nothing travels beside it. Their pair
:class:`Execution` (physics, body) is what the rollout reads; variants that share a plan set and
an execution share their plan outcomes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from cogmodel.geometry import GeometrySettings, RobotSpec
from cogmodel.physics import (
    DART,
    Engine,
    PerceivedStability,
    Perception,
    StabilityResult,
    StabilitySettings,
    check_thresholds,
    perceived_stabilities,
)
from cogmodel.scene import Problem, Scene
from cogmodel.symbolic.names import FIX_RULES, PLAN_SETS, FixRule
from cogmodel.symbolic.names import PlanSet as PlanSetName
from cogmodel.symbolic.search import DEFAULT_MAX_EXTRA_MOVES, SolutionSet, solve

#: Field metadata of a part's option added beyond the paper: a description
#: (:func:`cogmodel.model.variants.describe_part`) lists it only when it differs from its default.
DESCRIBED_IF_SET = {"described": "if set"}


@dataclass(frozen=True)
class PlanSet:
    """Which symbolic solutions a variant considers, and how the planner finds them.

    ``which``: ``efficient`` (Place only when no Fix is available) or ``all``; ``method``,
    ``seed``, ``fix_rule`` and ``max_extra_moves`` are passed to :func:`cogmodel.symbolic.solve`.
    ``method="sampled"`` (with its ``seed``) draws the plans by random walks for problems too
    large to enumerate (:mod:`cogmodel.symbolic.sampling`): P(one hand) is then an estimate
    with a Monte-Carlo standard error (``predictions.csv``'s ``p_one_hand_se``), and at most
    ``sampling.MAX_PLANS`` plans go through geometry and physics. The default stays the
    paper's exact enumeration.

    ``max_extra_moves`` bounds every problem's one-hand and two-hand solutions at the same
    distance from the shortest solution of their class (default 2: one extra Grasp+Place
    detour). The paper's rule alone ("raise the
    length bound until no new unique solution appears") does not terminate on our state space for
    the tower problems: solution counts grow with every extra detour, mostly two-hand ones, into
    the tens of thousands, so a budget would cut each problem at a different length. ``None``
    restores the unbounded rule, guarded by the planner's budget.

    ``steady`` (beyond the paper; off in the paper's variants) adds the Steady and Release
    moves: a free hand holds a block still while the other hand works on a block touching it
    (when steadying applies: :mod:`cogmodel.symbolic.rules`). It only adds two-hand solutions,
    and those pay for the extra moves in makespan and effort; the steadied block is fixed in
    the physics check, which is what they buy (a higher P(stable), a fall avoided). Listed in a
    description only when on (:data:`DESCRIBED_IF_SET`), so the paper's variants read as before.
    """

    which: PlanSetName = "efficient"
    method: Literal["enumerate", "mcts", "sampled"] = "enumerate"
    seed: int = 0
    fix_rule: FixRule = "final"
    max_extra_moves: int | None = DEFAULT_MAX_EXTRA_MOVES
    steady: bool = field(default=False, metadata=DESCRIBED_IF_SET)

    def __post_init__(self) -> None:
        if self.which not in PLAN_SETS:
            raise ValueError(f"plan set must be one of {PLAN_SETS}, got {self.which!r}")
        if self.fix_rule not in FIX_RULES:
            raise ValueError(f"fix rule must be one of {FIX_RULES}, got {self.fix_rule!r}")

    def solve(self, problem: Problem) -> SolutionSet:
        return solve(
            problem,
            plan_set=self.which,
            method=self.method,
            seed=self.seed,
            fix_rule=self.fix_rule,
            max_extra_moves=self.max_extra_moves,
            steady=self.steady,
        )


@dataclass(frozen=True)
class Physics:
    """How a plan's intermediate configurations are checked: an engine (:data:`DART`, the
    paper's; :data:`PYMUNK`, the 2D ablation; or None, the symbolic variants' "no check"), the
    stability statistic's settings (threshold, duration, burn-in: the paper's by default), and
    the observer's perception: None (the paper's) judges the configuration as encoded; a
    :class:`Perception` judges it by P(stable) under perceptual noise (the noisy variants; how
    P(stable) enters a plan is described in :mod:`cogmodel.model.rollout`).

    ``check_lifts`` (beyond the paper; off in the paper's variants) also checks each *lifted-load
    configuration*: the scene a moment into a Place or Fix, its load raised off its support by
    the geometry's lift height (3 cm, :func:`cogmodel.geometry.lifted`), the loads and any
    steadied block held. The paper checks only the end of each timestamp, when a grasped
    block still sits where it was, so the moment its support is left alone is never seen
    (problem 14: Y, 1.6 mm inside R's edge, once B is lifted off it). A lifted configuration
    counts like any other: its P(stable) enters the expected falls and ``p_stable``, and its
    unperturbed verdict a fall (see :mod:`cogmodel.model.rollout`). Listed in a description
    only when on (:data:`DESCRIBED_IF_SET`)."""

    engine: Engine | None = DART
    stability: StabilitySettings = field(default_factory=StabilitySettings)
    perception: Perception | None = None
    check_lifts: bool = field(default=False, metadata=DESCRIBED_IF_SET)

    def __post_init__(self) -> None:
        if self.engine is not None and not callable(getattr(self.engine, "simulation", None)):
            raise ValueError(
                "Physics.engine must be an engine (cogmodel.physics.DART, PYMUNK) or None, "
                f"got {self.engine!r}"
            )
        if self.check_lifts and self.engine is None:
            raise ValueError("Physics(check_lifts=True) needs an engine to check with")

    @property
    def name(self) -> str:
        """The engine's name, or ``none``: the label reports and ``solutions.csv`` use."""
        return NO_ENGINE if self.engine is None else self.engine.name

    def perceive(
        self, scene: Scene, held: frozenset[str], thresholds: tuple[float, ...]
    ) -> tuple[PerceivedStability, ...]:
        """The configuration's P(stable) under this physics' perception (which must be set) at
        each of ``thresholds`` in place of its own, sampled together, each as alone
        (:func:`~cogmodel.physics.perceived_stabilities`)."""
        if self.engine is None or self.perception is None:
            raise ValueError("Physics.perceive needs an engine and a perception")
        return perceived_stabilities(
            scene,
            self.perception,
            thresholds,
            engine=self.engine,
            held=held,
            settings=self.stability,
        )

    def check(self, scene: Scene, held: frozenset[str]) -> StabilityResult:
        """The configuration's verdict, simulated on to rest if it falls (the settled poses)."""
        return self.check_at(scene, held, (self.stability.threshold,))[0]

    def check_at(
        self, scene: Scene, held: frozenset[str], thresholds: tuple[float, ...]
    ) -> tuple[StabilityResult, ...]:
        """:meth:`check` at each of ``thresholds`` in place of its own, from one simulation,
        each as alone (:func:`~cogmodel.physics.check_thresholds`)."""
        if self.engine is None:
            raise ValueError("Physics(engine=None) checks nothing")
        return check_thresholds(
            scene, thresholds, engine=self.engine, held=held, settle=True, settings=self.stability
        )


#: The label of :class:`Physics` without an engine.
NO_ENGINE = "none"
#: No physics check (the symbolic variants).
NO_PHYSICS = Physics(engine=None)


@dataclass(frozen=True)
class Body:
    """The body that executes plans: the robot, its geometric solver's settings, and how it
    assigns the hands.

    ``choose_hands``: a plan says which hand does what only up to a mirror image (the planner
    keeps one of each pair), and a person uses whichever assignment suits the body. So both
    assignments, the plan's own and its mirror image (hands swapped; for a one-hand plan, the
    other hand), are always executed, and the outcome is the cheaper one that survives
    (geometry and physics), recorded as ``mirrored`` when it is the mirror image: the mirror
    image only when it survives and the own does not, or when both survive and the mirror's
    effort is lower than the own's by more than ``hand_tie`` of it (a tie, within the band,
    goes to the own assignment, so that near-equal efforts do not let last-bit noise of the
    solver decide). Both efforts are reported (:attr:`PlanOutcome.assignment_efforts`).
    False executes the plan's own assignment only.

    The geometric solver builds one robot per process from the default :class:`RobotSpec`, so
    other dimensions are refused here rather than silently ignored.
    """

    robot: RobotSpec = field(default_factory=RobotSpec)
    geometry: GeometrySettings = field(default_factory=GeometrySettings)
    choose_hands: bool = True
    hand_tie: float = 0.01

    def __post_init__(self) -> None:
        if self.robot != RobotSpec():
            raise ValueError("Body.robot: the geometric solver supports only the default RobotSpec")


@dataclass(frozen=True)
class Execution:
    """How plans are executed: by which body (None: no geometry, the plans stay symbolic) and
    checked by which physics. A physics check needs the geometric solution's configurations."""

    physics: Physics = NO_PHYSICS
    body: Body | None = None

    def __post_init__(self) -> None:
        if self.physics.engine is not None and self.body is None:
            raise ValueError("a physics check needs the geometric solution's configurations")
