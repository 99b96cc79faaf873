"""Choice rules: P(one hand) of a problem from the costs of its surviving solutions.

Predictions are kept as per-solution costs, not as probabilities, so that the fitting layer can
re-evaluate them cheaply for many temperatures beta. Every rule is vectorised over beta and works
in log space (log-sum-exp), so large beta * cost never overflows.

Edge cases, shared by all rules (before the lapse): no surviving one-hand solution gives
P(one) = 0, no two-hand solution gives P(one) = 1, and no solution at all gives P(one) = 0.5 (the
model has no opinion; :attr:`VariantPredictions.unsolved` counts these so a report can say so).
The lapse epsilon then mixes in a coin flip, p = (1 - epsilon) p + epsilon / 2, which keeps
likelihoods finite when a prediction is 0 or 1.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

import numpy as np
from scipy.special import expit, logsumexp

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
    """Maps one problem's solution costs to P(one hand), one value per beta."""

    lapse: float

    def p_one(self, solutions: SolutionCosts, betas: np.ndarray) -> np.ndarray: ...


def _betas(betas: np.ndarray | float) -> np.ndarray:
    b = np.atleast_1d(np.asarray(betas, dtype=float))
    if b.ndim != 1:
        raise ValueError(f"betas must be a scalar or a 1-d array, got shape {b.shape}")
    return b


def _check_lapse(lapse: float) -> None:
    if not 0.0 <= lapse <= 1.0:
        raise ValueError(f"lapse must lie in [0, 1], got {lapse}")


def _degenerate(solutions: SolutionCosts, n: int) -> np.ndarray | None:
    """P(one) when one class is empty, else None: the shared edge cases of every rule."""
    if not solutions.cost:
        return np.full(n, P_UNSOLVED)
    if solutions.n_one_hand == 0:
        return np.zeros(n)
    if solutions.n_two_hand == 0:
        return np.ones(n)
    return None


def _with_lapse(p: np.ndarray, lapse: float) -> np.ndarray:
    return (1.0 - lapse) * p + lapse / 2.0 if lapse else p


@dataclass(frozen=True)
class SumRule:
    """The paper's rule: sum of exp(-beta c) over one-hand solutions over the sum over all."""

    lapse: float = 0.0

    def __post_init__(self) -> None:
        _check_lapse(self.lapse)

    def p_one(self, solutions: SolutionCosts, betas: np.ndarray | float) -> np.ndarray:
        b = _betas(betas)
        p = _degenerate(solutions, b.size)
        if p is None:
            one, two = solutions.split()
            log_one = logsumexp(-b[:, None] * one[None, :], axis=1)
            log_two = logsumexp(-b[:, None] * two[None, :], axis=1)
            # P = 1 / (1 + sum_two / sum_one), a logistic of the log-ratio: stable at both ends.
            p = expit(log_one - log_two)
        return _with_lapse(p, self.lapse)


@dataclass(frozen=True)
class MeanRule:
    """Softmax over the two classes, each scored by the mean cost of its solutions.

    Unlike the sum rule, it does not favour the class that merely has more solutions.
    """

    lapse: float = 0.0

    def __post_init__(self) -> None:
        _check_lapse(self.lapse)

    def p_one(self, solutions: SolutionCosts, betas: np.ndarray | float) -> np.ndarray:
        b = _betas(betas)
        p = _degenerate(solutions, b.size)
        if p is None:
            one, two = solutions.split()
            p = expit(b * (two.mean() - one.mean()))
        return _with_lapse(p, self.lapse)


@dataclass(frozen=True)
class VariantPredictions:
    """One variant's predictions for a problem set, as a function of beta."""

    variant: str
    problems: tuple[int, ...]
    solutions: tuple[SolutionCosts, ...]
    rule: ChoiceRule

    def __post_init__(self) -> None:
        got = tuple(s.problem for s in self.solutions)
        if got != tuple(self.problems):
            raise ValueError(
                f"variant {self.variant}: solutions are for problems {got}, "
                f"expected {tuple(self.problems)}"
            )

    def p_one(self, betas: np.ndarray | float) -> np.ndarray:
        """P(one hand), shape (n_betas, n_problems)."""
        b = _betas(betas)
        out = np.empty((b.size, len(self.problems)))
        for j, sol in enumerate(self.solutions):
            out[:, j] = self.rule.p_one(sol, b)
        return out

    def with_lapse(self, lapse: float) -> VariantPredictions:
        """The same solutions under the same rule with another lapse rate."""
        return replace(self, rule=replace(self.rule, lapse=lapse))

    @property
    def unsolved(self) -> tuple[int, ...]:
        """Problems without any surviving solution (predicted at :data:`P_UNSOLVED`)."""
        return tuple(s.problem for s in self.solutions if not s.cost)

    def n_one_hand(self) -> np.ndarray:
        return np.array([s.n_one_hand for s in self.solutions], dtype=int)

    def n_two_hand(self) -> np.ndarray:
        return np.array([s.n_two_hand for s in self.solutions], dtype=int)
