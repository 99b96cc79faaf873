"""Likelihoods of per-problem data given the model's P(one hand), written as linear forms.

Every likelihood here has the shape ``loglik_i = sum_f x[f, i] * c[f, i] + const_i``: data
*features* ``x`` (counts, log ratings, ...) times *coefficients* ``c`` that depend only on the
prediction ``p_i`` and a nuisance parameter. That is what makes the bootstrap fast: a resampled
data set only changes the features and the problem weights, so its log-likelihood on a whole grid
of parameters is one matrix product (see :mod:`cogmodel.fitting.bootstrap`).

* :class:`Binomial` -- Exp 1 style data: ``value * n`` of ``n`` people used one hand. The count
  may be fractional (digitized proportions); the binomial coefficient uses the gamma function.
* :class:`BetaMean` -- Exp 2 style data: the mean of ``n`` ratings on a 0-1 scale, modelled as
  Beta(p * phi, (1 - p) * phi) with the precision ``phi`` estimated alongside beta. Means are first
  squeezed off the bounds, ``(y (n - 1) + 0.5) / n`` (Smithson & Verkuilen, 2006), so a mean of
  exactly 0 or 1 stays finite. A proper likelihood, so AIC and BIC compare across variants.
* :class:`Gaussian` -- least squares as a likelihood: ``y ~ Normal(p, sigma)``, sigma estimated.

Predictions are clipped to ``[EPS, 1 - EPS]``: a variant that predicts exactly 0 (no one-hand
solution survives) would otherwise make one contrary observation infinitely unlikely.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.special import betaln, gammaln

#: Predictions are clipped to [EPS, 1 - EPS] inside every likelihood.
EPS = 1e-6


class Likelihood(Protocol):
    """A per-problem log-likelihood in linear form, with at most one nuisance parameter."""

    name: str
    #: Name of the nuisance parameter (e.g. ``log_precision``), or None.
    nuisance: str | None
    nuisance_bounds: tuple[float, float]

    def nuisance_grid(self) -> np.ndarray: ...

    def features(self, value: np.ndarray, n: np.ndarray) -> np.ndarray:
        """Data features, shape ``(F, *value.shape)``."""
        ...

    def coefs(self, p: np.ndarray, nuisance: np.ndarray | float) -> np.ndarray:
        """Coefficients, shape ``(F, *broadcast(p, nuisance).shape)``."""
        ...

    def constant(self, value: np.ndarray, n: np.ndarray) -> np.ndarray:
        """The parameter-free part of each observation's log-likelihood."""
        ...


def clip(p: np.ndarray) -> np.ndarray:
    return np.clip(p, EPS, 1.0 - EPS)


def loglik_obs(
    lik: Likelihood,
    value: np.ndarray,
    n: np.ndarray,
    p: np.ndarray,
    nuisance: float | np.ndarray = 0.0,
) -> np.ndarray:
    """Log-likelihood of each observation (last axis) at predictions ``p``."""
    x = lik.features(value, n)
    c = lik.coefs(clip(p), nuisance)
    return (x * c).sum(axis=0) + lik.constant(value, n)


@dataclass(frozen=True)
class Binomial:
    """``value * n`` successes out of ``n`` (fractional counts allowed)."""

    name: str = "binomial"
    nuisance: str | None = None
    nuisance_bounds: tuple[float, float] = (0.0, 0.0)

    def nuisance_grid(self) -> np.ndarray:
        return np.zeros(1)

    def features(self, value: np.ndarray, n: np.ndarray) -> np.ndarray:
        k = np.asarray(value) * n
        return np.stack([k, n - k])

    def coefs(self, p: np.ndarray, nuisance: np.ndarray | float = 0.0) -> np.ndarray:
        p = np.asarray(p) + np.zeros_like(nuisance, dtype=float)
        return np.stack([np.log(p), np.log1p(-p)])

    def constant(self, value: np.ndarray, n: np.ndarray) -> np.ndarray:
        k = np.asarray(value) * n
        return gammaln(n + 1.0) - gammaln(k + 1.0) - gammaln(n - k + 1.0)


def squeeze(value: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Move a mean of ``n`` ratings off the bounds 0 and 1 (Smithson & Verkuilen, 2006)."""
    return (np.asarray(value) * (n - 1.0) + 0.5) / n


@dataclass(frozen=True)
class BetaMean:
    """Mean rating ~ Beta(p phi, (1 - p) phi); nuisance ``log_precision`` = log phi."""

    name: str = "beta"
    nuisance: str | None = "log_precision"
    nuisance_bounds: tuple[float, float] = (np.log(0.5), np.log(1e5))

    def nuisance_grid(self) -> np.ndarray:
        return np.linspace(np.log(1.0), np.log(1e4), 41)

    def features(self, value: np.ndarray, n: np.ndarray) -> np.ndarray:
        y = squeeze(value, n)
        return np.stack([np.log(y), np.log1p(-y), np.ones_like(y)])

    def coefs(self, p: np.ndarray, nuisance: np.ndarray | float) -> np.ndarray:
        phi = np.exp(nuisance)
        a, b = p * phi, (1.0 - p) * phi
        return np.stack([a - 1.0, b - 1.0, -betaln(a, b)])

    def constant(self, value: np.ndarray, n: np.ndarray) -> np.ndarray:
        return np.zeros(np.broadcast_shapes(np.shape(value), np.shape(n)))


@dataclass(frozen=True)
class Gaussian:
    """Least squares as a likelihood: value ~ Normal(p, sigma); nuisance ``log_sigma``."""

    name: str = "lsq"
    nuisance: str | None = "log_sigma"
    nuisance_bounds: tuple[float, float] = (np.log(1e-4), np.log(10.0))

    def nuisance_grid(self) -> np.ndarray:
        return np.linspace(np.log(1e-3), np.log(1.0), 41)

    def features(self, value: np.ndarray, n: np.ndarray) -> np.ndarray:
        y = np.asarray(value) + np.zeros_like(n, dtype=float)
        return np.stack([y * y, y, np.ones_like(y)])

    def coefs(self, p: np.ndarray, nuisance: np.ndarray | float) -> np.ndarray:
        var = np.exp(2.0 * np.asarray(nuisance))
        return np.stack(
            [
                -0.5 / var + 0.0 * p,
                p / var,
                -0.5 * p * p / var - 0.5 * np.log(2.0 * np.pi * var),
            ]
        )

    def constant(self, value: np.ndarray, n: np.ndarray) -> np.ndarray:
        return np.zeros(np.broadcast_shapes(np.shape(value), np.shape(n)))


#: Likelihood names accepted by the fitting API and the CLI.
METHODS = ("ml", "lsq")


def likelihood_for(kind: str, method: str = "ml") -> Likelihood:
    """The likelihood for a data kind: ``ml`` is binomial counts or beta means, ``lsq`` Gaussian."""
    if method == "lsq":
        return Gaussian()
    if method != "ml":
        raise ValueError(f"unknown fitting method {method!r} (expected one of {METHODS})")
    if kind == "binomial":
        return Binomial()
    if kind == "rating":
        return BetaMean()
    raise ValueError(f"unknown data kind {kind!r}")
