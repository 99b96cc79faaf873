"""Model variants as compositions of parts: plan set, physics, cost and choice rule.

As in PyDDM, every part is a small frozen value with declared parameters, so a lesion is a swap
of one part (:meth:`Variant.swap`) and two variants are equal exactly when their parts are. The
name is a label only; it takes no part in equality, so a renamed copy shares cached results.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace

from cogmodel.errors import CogmodelError
from cogmodel.model.choice import ChoiceRule, MeanRule, SumRule
from cogmodel.model.costs import Cost, Effort, FullCost, Makespan
from cogmodel.model.parameters import Parameter, parameters_of, qualified_values, set_values
from cogmodel.model.parts import DESCRIBED_IF_SET, Body, Execution, Physics, PlanSet
from cogmodel.physics import DART, PYMUNK, Engine, Perception


def describe_part(part: object) -> str:
    """A part as its class name and every field, ``FullCost(multi_block=0.5, fall=0.5)``; a
    field marked :data:`~cogmodel.model.parts.DESCRIBED_IF_SET` only when not at its default."""
    shown = [
        f
        for f in fields(part)  # type: ignore[arg-type]
        if f.metadata != DESCRIBED_IF_SET or getattr(part, f.name) != f.default
    ]
    params = ", ".join(f"{f.name}={getattr(part, f.name)!r}" for f in shown)
    return f"{type(part).__name__}({params})"


@dataclass(frozen=True)
class Variant:
    """One model: which plans, checked how, scored how, turned into P(one hand) how."""

    name: str = field(compare=False)
    plan_set: PlanSet
    physics: Physics
    cost: Cost
    choice: ChoiceRule
    body: Body = field(default_factory=Body)

    @property
    def needs_geometry(self) -> bool:
        """Physics checks the geometric solution's configurations; effort reads its motion."""
        return self.physics.engine is not None or self.cost.needs_geometry

    @property
    def execution(self) -> Execution:
        """How this variant's plans are executed (variants that share it share the outcomes)."""
        return Execution(self.physics, self.body if self.needs_geometry else None)

    def swap(self, name: str, **parts: object) -> Variant:
        """A lesion or extension: this variant with some parts replaced, under a new name."""
        return replace(self, name=name, **parts)

    def describe(self) -> str:
        return ", ".join(f"{f}={describe_part(getattr(self, f))}" for f in PARTS)

    def parameters(self) -> dict[str, Parameter]:
        """Every declared parameter of every part, by qualified name (``"cost.fall"``)."""
        return {f"{part}.{p.name}": p for part in PARTS for p in parameters_of(getattr(self, part))}

    def values(self) -> dict[str, float]:
        """The current value of every declared parameter, by qualified name."""
        return {
            n: float(getattr(getattr(self, n.split(".")[0]), p.name))
            for n, p in self.parameters().items()
        }

    def with_values(self, values: Mapping[str, float]) -> Variant:
        """This variant (same name) with some parameters changed; ``beta`` and ``lapse`` stand for
        ``choice.beta`` and ``choice.lapse``. An unknown name or a value out of bounds is a
        :class:`CogmodelError`."""
        named = qualified_values(self.name, values, self.parameters())
        parts: dict[str, object] = {}
        for part in PARTS:
            mine = {n.split(".", 1)[1]: v for n, v in named.items() if n.split(".")[0] == part}
            if mine:
                parts[part] = set_values(getattr(self, part), mine, f"{part}.")
        return replace(self, **parts)


#: A variant's parts, in the order :meth:`Variant.describe` lists them.
PARTS: tuple[str, ...] = ("plan_set", "physics", "cost", "choice", "body")


def _v(name: str, plans: str, engine: Engine | None, cost: Cost) -> Variant:
    return Variant(name, PlanSet(plans), Physics(engine), cost, SumRule())  # type: ignore[arg-type]


SYMBOLIC = _v("symbolic", "all", None, Makespan())
SYMBOLIC_EFFICIENT = _v("symbolic-efficient", "efficient", None, Makespan())
FULL = _v("full", "all", DART, FullCost())
FULL_EFFICIENT = _v("full-efficient", "efficient", DART, FullCost())
FULL_PYMUNK = _v("full-pymunk", "all", PYMUNK, FullCost())
FULL_EFFICIENT_PYMUNK = _v("full-efficient-pymunk", "efficient", PYMUNK, FullCost())
EFFORT = _v("effort", "all", DART, Effort())
EFFORT_EFFICIENT = _v("effort-efficient", "efficient", DART, Effort())
FULL_EFFICIENT_MEAN = FULL_EFFICIENT.swap("full-efficient-mean", choice=MeanRule())
FULL_NOISY = FULL.swap("full-noisy", physics=Physics(DART, perception=Perception()))
FULL_EFFICIENT_NOISY = FULL_EFFICIENT.swap(
    "full-efficient-noisy", physics=Physics(DART, perception=Perception())
)
#: Beyond the paper: a free hand may steady a block while the other hand works (the plan set's
#: ``steady`` option), and the moment a load is lifted off its support is checked too (the
#: physics' ``check_lifts``: that moment is the risk a steadying hand removes); deterministic
#: physics (the steady can only save a plan from a fall) and probabilistic physics (it also buys
#: P(stable), priced as expected falls). ``full-efficient-noisy-lifts`` is the lift check without
#: steadying: the lesion that separates the effect of the check from that of the steadying hand.
FULL_STEADY = FULL.swap(
    "full-steady",
    plan_set=PlanSet("all", steady=True),
    physics=Physics(DART, check_lifts=True),
)
FULL_EFFICIENT_NOISY_LIFTS = FULL_EFFICIENT_NOISY.swap(
    "full-efficient-noisy-lifts",
    physics=Physics(DART, perception=Perception(), check_lifts=True),
)
FULL_EFFICIENT_NOISY_STEADY = FULL_EFFICIENT_NOISY_LIFTS.swap(
    "full-efficient-noisy-steady", plan_set=PlanSet("efficient", steady=True)
)

#: The named variants: the paper's four lesion models first, then the ablations.
PRESETS: dict[str, Variant] = {
    v.name: v
    for v in (
        SYMBOLIC,
        SYMBOLIC_EFFICIENT,
        FULL,
        FULL_EFFICIENT,
        FULL_PYMUNK,
        FULL_EFFICIENT_PYMUNK,
        EFFORT,
        EFFORT_EFFICIENT,
        FULL_EFFICIENT_MEAN,
        FULL_NOISY,
        FULL_EFFICIENT_NOISY,
        FULL_STEADY,
        FULL_EFFICIENT_NOISY_LIFTS,
        FULL_EFFICIENT_NOISY_STEADY,
    )
}
#: The paper's four models (Figure 3).
PAPER_VARIANTS: tuple[str, ...] = ("symbolic", "symbolic-efficient", "full", "full-efficient")


def preset(name: str) -> Variant:
    """A named variant; the error lists the known names."""
    try:
        return PRESETS[name]
    except KeyError:
        raise CogmodelError(
            f"unknown variant {name!r}; known variants: {', '.join(PRESETS)}"
        ) from None
