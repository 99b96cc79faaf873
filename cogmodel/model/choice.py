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
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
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

if TYPE_CHECKING:
    from cogmodel.model.variants import Variant

#: P(one) of a problem without any surviving solution: no opinion either way.
P_UNSOLVED = 0.5


@dataclass(frozen=True)
class SolutionCosts:
    """The surviving solutions of one problem under one variant: hands used and cost of each."""

    problem: int
    one_hand: tuple[bool, ...]
    cost: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.one_hand) != len(self.cost):
            raise ValueError(
                f"problem {self.problem}: {len(self.one_hand)} one_hand flags "
                f"but {len(self.cost)} costs"
            )
        if not all(np.isfinite(self.cost)):
            raise ValueError(f"problem {self.problem}: costs must be finite, got {self.cost}")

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
        if p is None:
            p = self.p_classes(*solutions.split(), b)
        return mix_lapse(p, self.lapse)

    def p_classes(self, one: np.ndarray, two: np.ndarray, betas: np.ndarray) -> np.ndarray:
        """P(one hand) per beta from the one-hand and two-hand costs (both non-empty)."""
        raise NotImplementedError


@dataclass(frozen=True)
class SumRule(ClassRule):
    """The paper's rule: sum of exp(-beta c) over one-hand solutions over the sum over all.

    ``beta`` = 1 is the paper's formula (no temperature); a fit estimates it.
    """

    def p_classes(self, one: np.ndarray, two: np.ndarray, betas: np.ndarray) -> np.ndarray:
        log_one = logsumexp(-betas[:, None] * one[None, :], axis=1)
        log_two = logsumexp(-betas[:, None] * two[None, :], axis=1)
        # P = 1 / (1 + sum_two / sum_one), a logistic of the log-ratio: stable at both ends.
        return expit(log_one - log_two)


@dataclass(frozen=True)
class MeanRule(ClassRule):
    """Softmax over the two classes, each scored by the mean cost of its solutions.

    Unlike the sum rule, it does not favour the class that merely has more solutions. ``beta``
    defaults to 1, as in the sum rule.
    """

    def p_classes(self, one: np.ndarray, two: np.ndarray, betas: np.ndarray) -> np.ndarray:
        return expit(betas * (two.mean() - one.mean()))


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

    def p_one(self, betas: np.ndarray | float | None = None) -> np.ndarray:
        """P(one hand), shape (n_betas, n_problems); no betas: the rule's own beta."""
        b = normalise_betas(self.rule.beta if betas is None else betas)
        out = np.empty((b.size, len(self.problems)))
        for j, sol in enumerate(self.solutions):
            out[:, j] = self.rule.p_one(sol, b)
        return out

    def with_lapse(self, lapse: float) -> VariantPredictions:
        """The same solutions under the same rule with another lapse rate."""
        rule = replace(self.rule, lapse=lapse)
        model = None if self.model is None else replace(self.model, choice=rule)
        return replace(self, rule=rule, model=model)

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
                SolutionCosts(s.problem, s.one_hand, tuple(float(model.cost(o)) for o in alive))
                for s, alive in zip(self.solutions, self.alive, strict=True)
            )
        if model is not None:
            model = replace(model, choice=rule)
        return replace(self, solutions=solutions, rule=rule, model=model)

    @property
    def unsolved(self) -> tuple[int, ...]:
        """Problems without any surviving solution (predicted at :data:`P_UNSOLVED`)."""
        return tuple(s.problem for s in self.solutions if not s.cost)

    def n_one_hand(self) -> np.ndarray:
        return np.array([s.n_one_hand for s in self.solutions], dtype=int)

    def n_two_hand(self) -> np.ndarray:
        return np.array([s.n_two_hand for s in self.solutions], dtype=int)
