"""Choice rules: P(one hand) of a problem from the costs of its surviving solutions.

Predictions are kept as per-solution costs, not as probabilities, so that the fitting layer can
re-evaluate them cheaply for many temperatures beta. Every rule is vectorised over beta and works
in log space (log-sum-exp), so large beta * cost never overflows.

Edge cases, shared by all rules (before the lapse): no surviving one-hand solution gives
P(one) = 0, no two-hand solution gives P(one) = 1, and no solution at all gives P(one) = 0.5 (the
model has no opinion; :attr:`VariantPredictions.unsolved` counts these so a report can say so).
The lapse epsilon then mixes in a coin flip, p = (1 - epsilon) p + epsilon / 2, which keeps
likelihoods finite when a prediction is 0 or 1. Both steps are public (:func:`degenerate`,
:func:`mix_lapse`), with :func:`normalise_betas`, so that a new rule shares them.

A rule's fields ``beta`` and ``lapse`` are its declared parameters (see
:mod:`cogmodel.model.parameters`); ``beta`` is the temperature used when ``p_one`` gets no betas.
The paper's formula has beta = 1.

Many problems at once: :class:`VariantPredictions` pads every problem's one-hand and two-hand
costs into two (n_problems, longest) arrays with masks (:class:`PaddedClasses`), so a rule can
score all problems and betas in one array expression (:meth:`ClassRule.p_classes_padded`; the
fitting calls ``p_one`` thousands of times). A rule that writes only ``p_classes`` is scored
problem by problem, with the very same numbers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING, ClassVar, Protocol, runtime_checkable

import numpy as np
from scipy.special import expit, logsumexp

from cogmodel.errors import CogmodelError
from cogmodel.model.outcome import PlanOutcome
from cogmodel.model.parameters import (
    BETA_MAX,
    Parameter,
    parameters_of,
    qualified_values,
    set_values,
    values_of,
)
from cogmodel.symbolic.sampling import delta_se

if TYPE_CHECKING:
    from cogmodel.model.variants import Variant

#: P(one) of a problem without any surviving solution: no opinion either way.
P_UNSOLVED = 0.5


@dataclass(frozen=True)
class SolutionCosts:
    """The surviving solutions of one problem under one variant: hands used and cost of each.

    A sampled plan set (:mod:`cogmodel.symbolic.sampling`) also gives each solution its
    ``weight`` (what it stands for in the population: the mean over its class's walks of the
    walk value v) and ``weight_sq`` (the mean of v squared), and ``walks`` per class (one-hand,
    two-hand); the sums over a class then estimate the population's (:func:`sampled_se` gives
    the standard error). Empty weights: every solution counts once (an enumerated set)."""

    problem: int
    one_hand: tuple[bool, ...]
    cost: tuple[float, ...]
    weight: tuple[float, ...] = ()
    weight_sq: tuple[float, ...] = ()
    walks: tuple[int, int] = (0, 0)

    def __post_init__(self) -> None:
        if len(self.one_hand) != len(self.cost):
            raise ValueError(
                f"problem {self.problem}: {len(self.one_hand)} one_hand flags "
                f"but {len(self.cost)} costs"
            )
        if self.weight and not len(self.weight) == len(self.weight_sq) == len(self.cost):
            raise ValueError(f"problem {self.problem}: weights do not match the solutions")
        if not all(np.isfinite(self.cost)):
            raise ValueError(f"problem {self.problem}: costs must be finite, got {self.cost}")

    @property
    def sampled(self) -> bool:
        return bool(self.walks[0] or self.walks[1])

    def split_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """Weights of the one-hand and of the two-hand solutions (all 1 without a sample)."""
        w = np.asarray(self.weight if self.weight else [1.0] * len(self.cost), dtype=float)
        mask = np.asarray(self.one_hand, dtype=bool)
        return w[mask], w[~mask]

    @property
    def n_one_hand(self) -> int:
        return sum(self.one_hand)

    @property
    def n_two_hand(self) -> int:
        return len(self.one_hand) - self.n_one_hand

    def split(self) -> tuple[np.ndarray, np.ndarray]:
        """Costs of the one-hand and of the two-hand solutions."""
        cost = np.asarray(self.cost, dtype=float)
        mask = np.asarray(self.one_hand, dtype=bool)
        return cost[mask], cost[~mask]


@runtime_checkable
class ChoiceRule(Protocol):
    """Maps one problem's solution costs to P(one hand), one value per beta (default: its own)."""

    beta: float
    lapse: float

    def p_one(
        self, solutions: SolutionCosts, betas: np.ndarray | float | None = None
    ) -> np.ndarray: ...


#: The declared parameters of the choice rules (see :mod:`cogmodel.model.parameters`).
BETA = Parameter(
    "beta",
    0.0,
    BETA_MAX,
    "1/cost",
    "temperature of the softmax over plan costs; 0 = every solution equally likely",
)
LAPSE = Parameter(
    "lapse",
    0.0,
    1.0,
    "probability",
    "share of choices made by a coin flip instead of by the costs",
)


def normalise_betas(betas: np.ndarray | float) -> np.ndarray:
    """Betas as a 1-d float array (a scalar becomes one value)."""
    b = np.atleast_1d(np.asarray(betas, dtype=float))
    if b.ndim != 1:
        raise ValueError(f"betas must be a scalar or a 1-d array, got shape {b.shape}")
    return b


def check_lapse(lapse: float) -> None:
    if not 0.0 <= lapse <= 1.0:
        raise ValueError(f"lapse must lie in [0, 1], got {lapse}")


def _check_beta(beta: float) -> None:
    if not (np.isfinite(beta) and beta >= 0.0):
        raise ValueError(f"beta must be finite and non-negative, got {beta}")


def degenerate(solutions: SolutionCosts, n: int) -> np.ndarray | None:
    """P(one) for ``n`` betas when one class is empty, else None: the edge cases of every rule.

    No solution at all: :data:`P_UNSOLVED`; no one-hand solution: 0; no two-hand solution: 1.
    """
    if not solutions.cost:
        return np.full(n, P_UNSOLVED)
    if solutions.n_one_hand == 0:
        return np.zeros(n)
    if solutions.n_two_hand == 0:
        return np.ones(n)
    return None


@dataclass(frozen=True, eq=False)
class PaddedClasses:
    """Some problems' one-hand and two-hand costs, each class padded to its longest.

    ``one[i, :n]`` are the i-th problem's n one-hand costs in solution order (``two`` likewise);
    padding entries hold +inf (a cost nobody would choose) and are False in the masks. Use the
    masks, not the padding values, in arithmetic: beta 0 times inf is nan.
    """

    one: np.ndarray
    one_mask: np.ndarray
    two: np.ndarray
    two_mask: np.ndarray

    @classmethod
    def of(cls, solutions: Sequence[SolutionCosts]) -> PaddedClasses:
        split = [s.split() for s in solutions]
        one, one_mask = _pad([o for o, _ in split])
        two, two_mask = _pad([t for _, t in split])
        return cls(one, one_mask, two, two_mask)


def _pad(costs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Costs of each problem as rows padded with +inf to the longest, and the mask of real ones."""
    width = max((c.size for c in costs), default=0)
    out = np.full((len(costs), width), np.inf)
    mask = np.zeros((len(costs), width), dtype=bool)
    for i, c in enumerate(costs):
        out[i, : c.size] = c
        mask[i, : c.size] = True
    return out, mask


#: Problems with at most this many solutions share the first band of :class:`ClassCosts`.
BAND_MIN_WIDTH = 16
#: What one more rule call per band costs, in padded entries x betas (measured: about 6000 on
#: the paper's problems); it decides between one padding and bands (:meth:`ClassCosts.layout`).
CALL_COST = 6000


@dataclass(frozen=True, eq=False)
class ClassCosts:
    """A problem set's costs by class, ready to be scored all at once by a :class:`ClassRule`.

    ``edge`` is P(one) (before the lapse) of every problem with an empty class
    (:func:`degenerate`; NaN for the others). The others are padded twice, as pairs of (their
    columns, :class:`PaddedClasses`): ``whole``, one padding to the longest classes, and
    ``bands``, grouped by solution count so that padding stays below twice the real entries
    (one problem with 180 solutions would otherwise pad all 34 to 180).
    """

    n_problems: int
    edge: np.ndarray
    whole: tuple[tuple[np.ndarray, PaddedClasses], ...]
    bands: tuple[tuple[np.ndarray, PaddedClasses], ...]
    #: The problems of sampled plan sets (weighted solutions), scored one by one.
    sampled: tuple[tuple[int, SolutionCosts], ...] = ()

    @classmethod
    def of(cls, solutions: Sequence[SolutionCosts]) -> ClassCosts:
        edge = np.full(len(solutions), np.nan)
        by_band: dict[int, list[int]] = {}
        sampled = []
        for j, s in enumerate(solutions):
            p = degenerate(s, 1)
            if p is not None:
                edge[j] = p[0]
                continue
            if s.sampled:
                sampled.append((j, s))
                continue
            width = max(len(s.cost), BAND_MIN_WIDTH)
            by_band.setdefault(int(np.ceil(np.log2(width))), []).append(j)

        def padded(cols: list[int]) -> tuple[np.ndarray, PaddedClasses]:
            return np.array(cols, dtype=int), PaddedClasses.of([solutions[j] for j in cols])

        both = sorted(j for cols in by_band.values() for j in cols)
        whole = (padded(both),) if both else ()
        bands = tuple(padded(cols) for _, cols in sorted(by_band.items()))
        return cls(len(solutions), edge, whole, bands, tuple(sampled))

    def layout(self, n_betas: int) -> tuple[tuple[np.ndarray, PaddedClasses], ...]:
        """The cheaper padding for ``n_betas``: ``whole`` for a single beta (the optimisers'
        calls, where each call's overhead dominates), ``bands`` for a grid of betas."""

        def cost(layout: tuple[tuple[np.ndarray, PaddedClasses], ...]) -> int:
            entries = sum(c.one.size + c.two.size for _, c in layout)
            return len(layout) * CALL_COST + n_betas * entries

        return min(self.whole, self.bands, key=cost)


def padded_logsumexp(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """log sum exp of ``x`` over the masked entries of the last axis (-inf for an empty row).

    The same steps as :func:`scipy.special.logsumexp`: the maxima are taken out of the sum and
    counted, log(sum) = max + log(count) + log1p(rest / count), which keeps the result exact when
    one term dominates.
    """
    x = np.where(mask, x, -np.inf)
    top = x.max(axis=-1, keepdims=True)
    top[~np.isfinite(top)] = 0.0
    is_top = x == top
    count = is_top.sum(axis=-1, keepdims=True)
    np.copyto(x, -np.inf, where=is_top)
    x -= top
    rest = np.exp(x, out=x).sum(axis=-1, keepdims=True)
    with np.errstate(divide="ignore"):
        out = np.log1p(rest / np.maximum(count, 1)) + np.log(count) + top
    return out[..., 0]


def mix_lapse(p: np.ndarray, lapse: float) -> np.ndarray:
    """The lapse mix: (1 - lapse) p + lapse / 2 (p itself, untouched, when lapse is 0)."""
    return (1.0 - lapse) * p + lapse / 2.0 if lapse else p


@dataclass(frozen=True)
class ClassRule:
    """A choice rule that compares the two classes of solutions, one-hand and two-hand.

    It owns what every such rule shares: the parameters ``beta`` (the temperature; 1 is the
    paper's formula, which has none) and ``lapse``, the edge cases (:func:`degenerate`) and the
    lapse mix (:func:`mix_lapse`). A rule is a subclass that says how the costs of the two
    classes give P(one hand), one value per beta, in :meth:`p_classes`.
    """

    lapse: float = 0.0
    beta: float = 1.0
    parameters: ClassVar[tuple[Parameter, ...]] = (BETA, LAPSE)

    def __post_init__(self) -> None:
        check_lapse(self.lapse)
        _check_beta(self.beta)

    def p_one(
        self, solutions: SolutionCosts, betas: np.ndarray | float | None = None
    ) -> np.ndarray:
        b = normalise_betas(self.beta if betas is None else betas)
        p = degenerate(solutions, b.size)
        if p is None and solutions.sampled:
            p = self.p_weighted(*solutions.split(), *solutions.split_weights(), b)
        elif p is None:
            p = self.p_classes(*solutions.split(), b)
        return mix_lapse(p, self.lapse)

    def p_classes(self, one: np.ndarray, two: np.ndarray, betas: np.ndarray) -> np.ndarray:
        """P(one hand) per beta from the one-hand and two-hand costs (both non-empty)."""
        raise NotImplementedError

    def p_weighted(
        self, one: np.ndarray, two: np.ndarray, w_one: np.ndarray, w_two: np.ndarray, betas
    ) -> np.ndarray:
        """:meth:`p_classes` of a sampled plan set: each solution counts ``w`` times."""
        raise CogmodelError(f"{type(self).__name__} does not score sampled plan sets")

    def p_classes_padded(
        self,
        one: np.ndarray,
        one_mask: np.ndarray,
        two: np.ndarray,
        two_mask: np.ndarray,
        betas: np.ndarray,
    ) -> np.ndarray:
        """P(one hand), shape (n_betas, n_problems), of padded problems (see
        :class:`PaddedClasses`; every row has both classes). This default calls
        :meth:`p_classes` per problem; a rule overrides it to score all problems at once."""
        out = np.empty((betas.size, one.shape[0]))
        for j in range(one.shape[0]):
            out[:, j] = self.p_classes(one[j, one_mask[j]], two[j, two_mask[j]], betas)
        return out

    def p_problems(self, costs: ClassCosts, betas: np.ndarray) -> np.ndarray:
        """P(one hand), shape (n_betas, n_problems), of a whole problem set: the edge cases,
        :meth:`p_classes_padded` per band of the others, :meth:`p_weighted` per sampled
        problem, then the lapse (as :meth:`p_one`)."""
        p = np.broadcast_to(costs.edge, (betas.size, costs.n_problems)).copy()
        for cols, c in costs.layout(betas.size):
            p[:, cols] = self.p_classes_padded(c.one, c.one_mask, c.two, c.two_mask, betas)
        for j, s in costs.sampled:
            p[:, j] = self.p_weighted(*s.split(), *s.split_weights(), betas)
        return mix_lapse(p, self.lapse)


def _row(weights: np.ndarray | None) -> np.ndarray | None:
    return None if weights is None else weights[None, :]


@dataclass(frozen=True)
class SumRule(ClassRule):
    """The paper's rule: sum of exp(-beta c) over one-hand solutions over the sum over all.

    ``beta`` = 1 is the paper's formula (no temperature); a fit estimates it.
    """

    def p_classes(self, one: np.ndarray, two: np.ndarray, betas: np.ndarray) -> np.ndarray:
        return self.p_weighted(one, two, None, None, betas)

    def p_weighted(
        self,
        one: np.ndarray,
        two: np.ndarray,
        w_one: np.ndarray | None,
        w_two: np.ndarray | None,
        betas,
    ) -> np.ndarray:
        """(Weights None: every solution counts once, :meth:`p_classes`.)"""
        log_one = logsumexp(-betas[:, None] * one[None, :], axis=1, b=_row(w_one))
        log_two = logsumexp(-betas[:, None] * two[None, :], axis=1, b=_row(w_two))
        # P = 1 / (1 + sum_two / sum_one), a logistic of the log-ratio: stable at both ends.
        return expit(log_one - log_two)

    def p_classes_padded(
        self,
        one: np.ndarray,
        one_mask: np.ndarray,
        two: np.ndarray,
        two_mask: np.ndarray,
        betas: np.ndarray,
    ) -> np.ndarray:
        b = -betas[:, None, None]
        log_one = padded_logsumexp(b * np.where(one_mask, one, 0.0), one_mask)
        log_two = padded_logsumexp(b * np.where(two_mask, two, 0.0), two_mask)
        return expit(log_one - log_two)


@dataclass(frozen=True)
class MeanRule(ClassRule):
    """Softmax over the two classes, each scored by the mean cost of its solutions.

    Unlike the sum rule, it does not favour the class that merely has more solutions. ``beta``
    defaults to 1, as in the sum rule.
    """

    def p_classes(self, one: np.ndarray, two: np.ndarray, betas: np.ndarray) -> np.ndarray:
        return expit(betas * (two.mean() - one.mean()))

    def p_weighted(
        self, one: np.ndarray, two: np.ndarray, w_one: np.ndarray, w_two: np.ndarray, betas
    ) -> np.ndarray:
        mean_one = (w_one * one).sum() / w_one.sum()
        mean_two = (w_two * two).sum() / w_two.sum()
        return expit(betas * (mean_two - mean_one))

    def p_classes_padded(
        self,
        one: np.ndarray,
        one_mask: np.ndarray,
        two: np.ndarray,
        two_mask: np.ndarray,
        betas: np.ndarray,
    ) -> np.ndarray:
        mean_one = np.where(one_mask, one, 0.0).sum(axis=1) / one_mask.sum(axis=1)
        mean_two = np.where(two_mask, two, 0.0).sum(axis=1) / two_mask.sum(axis=1)
        return expit(betas[:, None] * (mean_two - mean_one)[None, :])


@dataclass(frozen=True)
class VariantPredictions:
    """One variant's predictions for a problem set, as a function of beta.

    ``model`` is the variant they came from and ``alive`` each problem's surviving outcomes in
    the order of ``solutions`` (both filled by :func:`cogmodel.model.predict.run_model`); with
    them :meth:`with_values` can re-score the same outcomes under other cost parameters.
    """

    variant: str
    problems: tuple[int, ...]
    solutions: tuple[SolutionCosts, ...]
    rule: ChoiceRule
    model: Variant | None = None
    alive: tuple[tuple[PlanOutcome, ...], ...] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        got = tuple(s.problem for s in self.solutions)
        if got != tuple(self.problems):
            raise ValueError(
                f"variant {self.variant}: solutions are for problems {got}, "
                f"expected {tuple(self.problems)}"
            )
        if self.alive is not None and tuple(map(len, self.alive)) != tuple(
            len(s.cost) for s in self.solutions
        ):
            raise ValueError(f"variant {self.variant}: alive outcomes do not match the solutions")

    @cached_property
    def classes(self) -> ClassCosts:
        """The solutions' costs padded by class, for a :class:`ClassRule` to score at once."""
        return ClassCosts.of(self.solutions)

    def p_one(self, betas: np.ndarray | float | None = None) -> np.ndarray:
        """P(one hand), shape (n_betas, n_problems); no betas: the rule's own beta."""
        b = normalise_betas(self.rule.beta if betas is None else betas)
        if isinstance(self.rule, ClassRule):
            return self.rule.p_problems(self.classes, b)
        out = np.empty((b.size, len(self.problems)))
        for j, sol in enumerate(self.solutions):
            out[:, j] = self.rule.p_one(sol, b)
        return out

    def p_one_se(self, betas: np.ndarray | float | None = None) -> np.ndarray:
        """The Monte-Carlo standard error of :meth:`p_one`, shape (n_betas, n_problems): NaN
        for an enumerated plan set (no sampling error), see :func:`sampled_se` for a sampled one."""
        b = normalise_betas(self.rule.beta if betas is None else betas)
        out = np.full((b.size, len(self.problems)), np.nan)
        for j, sol in enumerate(self.solutions):
            if sol.sampled:
                out[:, j] = sampled_se(sol, self.rule, b)
        return out

    def _same_solutions(self, other: VariantPredictions) -> VariantPredictions:
        """``other`` (with these very solutions) sharing the padded costs instead of re-padding:
        the fitting re-creates predictions with another lapse in every likelihood call (the
        costs are padded here if need be, so that a chain of copies pads once)."""
        if other.solutions is self.solutions:
            other.__dict__["classes"] = self.classes
        return other

    def with_lapse(self, lapse: float) -> VariantPredictions:
        """The same solutions under the same rule with another lapse rate."""
        rule = replace(self.rule, lapse=lapse)
        model = None if self.model is None else replace(self.model, choice=rule)
        return self._same_solutions(replace(self, rule=rule, model=model))

    def parameters(self) -> dict[str, Parameter]:
        """Declared parameters by qualified name: the model's, and the choice rule's of ``rule``."""
        model = self.model.parameters() if self.model else {}
        rule = {f"choice.{p.name}": p for p in parameters_of(self.rule)}
        return {n: p for n, p in model.items() if not n.startswith("choice.")} | rule

    def values(self) -> dict[str, float]:
        """The current value of every declared parameter, by qualified name."""
        model = self.model.values() if self.model else {}
        rule = {f"choice.{n}": v for n, v in values_of(self.rule).items()}
        return {n: v for n, v in model.items() if not n.startswith("choice.")} | rule

    def with_values(self, values: Mapping[str, float]) -> VariantPredictions:
        """These predictions with other parameter values (qualified names, or ``beta``/``lapse``).

        Choice-rule parameters replace the rule (cheap); cost parameters re-score every surviving
        outcome with the changed cost part, which needs ``model`` and ``alive``. Parameters of
        other parts change the outcomes themselves: run the model again for those.
        """
        named = qualified_values(self.variant, values, self.parameters())
        if not named:
            return self
        choice = {n.removeprefix("choice."): v for n, v in named.items() if n.startswith("choice.")}
        rule = set_values(self.rule, choice, "choice.")
        rest = {n: v for n, v in named.items() if not n.startswith("choice.")}
        model, solutions = self.model, self.solutions
        if rest:
            outside = [n for n in rest if not n.startswith("cost.")]
            if outside:
                raise CogmodelError(
                    f"variant {self.variant}: {', '.join(outside)} change the plan outcomes; "
                    "run the model again instead of re-scoring its predictions"
                )
            if model is None or self.alive is None:
                raise CogmodelError(
                    f"variant {self.variant}: re-scoring with other cost parameters needs the "
                    "model and its surviving outcomes (predictions from run_model)"
                )
            model = model.with_values(rest)
            solutions = tuple(
                replace(s, cost=tuple(float(model.cost(o)) for o in alive))
                for s, alive in zip(self.solutions, self.alive, strict=True)
            )
        if model is not None:
            model = replace(model, choice=rule)
        return self._same_solutions(replace(self, solutions=solutions, rule=rule, model=model))

    @property
    def unsolved(self) -> tuple[int, ...]:
        """Problems without any surviving solution (predicted at :data:`P_UNSOLVED`)."""
        return tuple(s.problem for s in self.solutions if not s.cost)

    def n_one_hand(self) -> np.ndarray:
        return np.array([s.n_one_hand for s in self.solutions], dtype=int)

    def n_two_hand(self) -> np.ndarray:
        return np.array([s.n_two_hand for s in self.solutions], dtype=int)


def sampled_se(solutions: SolutionCosts, rule: ChoiceRule, betas: np.ndarray) -> np.ndarray:
    """The Monte-Carlo standard error of a sampled plan set's P(one hand) under the sum rule,
    one value per beta: per class, the walks' values v exp(-beta c) (0 for a walk that found no
    surviving solution) have mean S and variance E[(v g)^2] - S^2; S_one / (S_one + S_two) gets
    its standard error by the delta method (the classes' walks are independent), times
    1 - lapse. A class without a surviving sampled solution gives 0: the sample cannot tell
    how wrong it is there. Other rules: NaN (not derived)."""
    if not isinstance(rule, SumRule):
        return np.full(betas.size, np.nan)
    cost = np.asarray(solutions.cost, dtype=float)
    weight = np.asarray(solutions.weight, dtype=float)
    square = np.asarray(solutions.weight_sq, dtype=float)
    mask = np.asarray(solutions.one_hand, dtype=bool)
    sums, variances = [], []
    for cls, walks in ((mask, solutions.walks[0]), (~mask, solutions.walks[1])):
        g = np.exp(-betas[:, None] * cost[None, cls])
        mean = (weight[cls] * g).sum(axis=1)
        second = (square[cls] * g**2).sum(axis=1)
        sums.append(mean)
        variances.append(np.maximum(second - mean**2, 0.0) / max(walks - 1, 1))
    return (1.0 - rule.lapse) * delta_se(sums[0], sums[1], variances[0], variances[1])
