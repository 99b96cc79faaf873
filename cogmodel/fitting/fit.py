"""Maximum-likelihood fits of the temperature beta (and a lapse) per variant and experiment.

A fit starts from the best point of a parameter grid (the same grid the bootstrap uses, so a
multi-modal likelihood cannot trap the optimiser in a poor local optimum), then a statsmodels
:class:`~statsmodels.base.model.GenericLikelihoodModel` refines it with scipy's bounded L-BFGS-B and
supplies the log-likelihood, AIC, BIC and standard errors (numerical Hessian). The nuisance
parameter of the likelihood (beta precision, Gaussian sigma) counts as a parameter in AIC and BIC.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Protocol

import numpy as np
from statsmodels.base.model import GenericLikelihoodModel

from cogmodel.fitting.data import Observations, columns_for
from cogmodel.fitting.likelihood import Likelihood, clip, likelihood_for, loglik_obs

#: Largest temperature considered; a fit that ends here prefers a deterministic choice.
BETA_MAX = 50.0
#: Grid of temperatures: 0 (all solutions equally likely) and 120 log-spaced values up to BETA_MAX.
BETA_GRID = np.concatenate([[0.0], np.geomspace(0.01, BETA_MAX, 120)])
#: Grid of lapse rates for variants that fit one.
LAPSE_GRID = np.linspace(0.0, 0.5, 11)
LAPSE_MAX = 0.99


class Predictions(Protocol):
    """What the fitting needs from a variant (``cogmodel.model.choice.VariantPredictions``)."""

    variant: str
    problems: tuple[int, ...]

    def p_one(self, betas: np.ndarray | float) -> np.ndarray: ...

    def with_lapse(self, lapse: float) -> Predictions: ...


def uses_lapse(predictions: Predictions) -> bool:
    """A variant whose choice rule has a non-zero lapse fits it as a free parameter."""
    return float(getattr(getattr(predictions, "rule", None), "lapse", 0.0) or 0.0) > 0.0


@dataclass(frozen=True, eq=False)
class FitSpec:
    """One variant against one experiment's data under one likelihood: what any fit needs."""

    predictions: Predictions
    observations: Observations
    likelihood: Likelihood
    fit_lapse: bool = False

    @cached_property
    def columns(self) -> np.ndarray:
        return columns_for(
            self.predictions.problems,
            self.observations.problems,
            f"the predictions of variant {self.predictions.variant}",
        )

    @property
    def param_names(self) -> tuple[str, ...]:
        names = ("beta",) + (("lapse",) if self.fit_lapse else ())
        return names + ((self.likelihood.nuisance,) if self.likelihood.nuisance else ())

    @property
    def bounds(self) -> list[tuple[float, float]]:
        b = [(0.0, BETA_MAX)] + ([(0.0, LAPSE_MAX)] if self.fit_lapse else [])
        return b + ([self.likelihood.nuisance_bounds] if self.likelihood.nuisance else [])

    def predict(self, params: np.ndarray) -> np.ndarray:
        """P(one hand) for each observed problem at ``params``."""
        if not self.fit_lapse:
            return self.predictions.p_one(float(params[0]))[0, self.columns]
        # numerical derivatives step just outside the bounds; the rule rejects a negative lapse
        preds = self.predictions.with_lapse(float(np.clip(params[1], 0.0, 1.0)))
        return preds.p_one(float(params[0]))[0, self.columns]

    def nuisance(self, params: np.ndarray) -> float:
        return float(params[-1]) if self.likelihood.nuisance else 0.0

    def loglikeobs(self, params: np.ndarray) -> np.ndarray:
        obs = self.observations
        return loglik_obs(
            self.likelihood, obs.value, obs.n, self.predict(params), self.nuisance(params)
        )

    # -- the parameter grid, shared by the start of every fit and by the bootstrap ------------
    @cached_property
    def grid_predictions(self) -> np.ndarray:
        """P(one) on the grid, shape (n_lapses, n_betas, n_problems)."""
        if not self.fit_lapse:
            return self.predictions.p_one(BETA_GRID)[None, :, self.columns]
        return np.stack(
            [self.predictions.with_lapse(lp).p_one(BETA_GRID)[:, self.columns] for lp in LAPSE_GRID]
        )

    @cached_property
    def grid_params(self) -> np.ndarray:
        """Every grid point as a parameter vector, shape (G, n_params); nuisance varies fastest."""
        lapses = LAPSE_GRID if self.fit_lapse else np.zeros(1)
        axes = [lapses, BETA_GRID, self.likelihood.nuisance_grid()]
        mesh = np.meshgrid(*axes, indexing="ij")
        lapse, beta, nuis = (m.ravel() for m in mesh)
        cols = [beta] + ([lapse] if self.fit_lapse else [])
        cols += [nuis] if self.likelihood.nuisance else []
        return np.column_stack(cols)

    @cached_property
    def grid_coefs(self) -> np.ndarray:
        """Likelihood coefficients on the grid, shape (F, G, n_problems)."""
        p = clip(self.grid_predictions)[:, :, None, :]
        nuis = self.likelihood.nuisance_grid()[None, None, :, None]
        c = self.likelihood.coefs(p, nuis)
        return c.reshape(c.shape[0], -1, c.shape[-1])

    @cached_property
    def grid_p_index(self) -> np.ndarray:
        """For each grid point, the row of ``grid_predictions`` reshaped to (L * B, I)."""
        n_nuis = self.likelihood.nuisance_grid().size
        return np.arange(self.grid_coefs.shape[1]) // n_nuis

    def grid_loglik_obs(self) -> np.ndarray:
        """Per-problem log-likelihood on the grid, shape (G, n_problems)."""
        obs = self.observations
        x = self.likelihood.features(obs.value, obs.n)
        return np.einsum("fi,fgi->gi", x, self.grid_coefs) + self.likelihood.constant(
            obs.value, obs.n
        )


class ChoiceModel(GenericLikelihoodModel):
    """statsmodels' view of a :class:`FitSpec`: one observation per problem."""

    def __init__(self, spec: FitSpec) -> None:
        self.spec = spec
        super().__init__(spec.observations.value, extra_params_names=list(spec.param_names))

    def loglikeobs(self, params: np.ndarray) -> np.ndarray:
        return self.spec.loglikeobs(np.asarray(params, dtype=float))


@dataclass(frozen=True, eq=False)
class Fit:
    """The maximum-likelihood fit of one variant to one experiment."""

    variant: str
    experiment: str
    likelihood: str
    params: dict[str, float]
    se: dict[str, float]
    loglik: float
    aic: float
    bic: float
    r: float
    rmse: float
    problems: tuple[int, ...]
    observed: np.ndarray
    predicted: np.ndarray
    converged: bool
    results: Any = field(repr=False, default=None)

    @property
    def beta(self) -> float:
        return self.params["beta"]

    @property
    def lapse(self) -> float:
        return self.params.get("lapse", float("nan"))


def pearson_r(x: np.ndarray, y: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """(Weighted) Pearson r along the last axis; NaN where either side is constant."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    w = np.ones(np.broadcast_shapes(x.shape, y.shape)) if w is None else np.asarray(w, float)
    total = w.sum(-1, keepdims=True)
    dx = x - (w * x).sum(-1, keepdims=True) / total
    dy = y - (w * y).sum(-1, keepdims=True) / total
    sxy = (w * dx * dy).sum(-1)
    sxx, syy = (w * dx * dx).sum(-1), (w * dy * dy).sum(-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = sxy / np.sqrt(sxx * syy)
    tiny = 1e-12 * np.maximum(1.0, total[..., 0])
    return np.where((sxx > tiny) & (syy > tiny), r, np.nan)


def rmse(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(x) - np.asarray(y)) ** 2)))


def make_spec(
    predictions: Predictions,
    observations: Observations,
    method: str = "ml",
    fit_lapse: bool | None = None,
) -> FitSpec:
    """The spec for a variant and an experiment; the likelihood follows the data kind."""
    return FitSpec(
        predictions=predictions,
        observations=observations,
        likelihood=likelihood_for(observations.kind, method),
        fit_lapse=uses_lapse(predictions) if fit_lapse is None else fit_lapse,
    )


def _at_bound(value: float, bounds: tuple[float, float]) -> bool:
    return bool(np.isclose(value, bounds[0], atol=1e-6) or np.isclose(value, bounds[1], atol=1e-6))


def fit(spec: FitSpec) -> Fit:
    """Maximum-likelihood fit: grid, :func:`refine`, then statsmodels (scipy L-BFGS-B, bounded)."""
    grid = spec.grid_loglik_obs().sum(axis=1)
    start = refine(spec, np.ones(spec.observations.n_problems), spec.grid_params[np.argmax(grid)])
    model = ChoiceModel(spec)
    with warnings.catch_warnings():
        # statsmodels warns about df bookkeeping without exog and about singular Hessians at a
        # bound; both are handled below (SEs at a bound are reported as NaN).
        warnings.simplefilter("ignore")
        res = model.fit(start_params=start, method="lbfgs", bounds=spec.bounds, disp=0)
        bse = np.asarray(res.bse, dtype=float)
    params = np.asarray(res.params, dtype=float)
    if res.llf < spec.loglikeobs(start).sum():  # never end worse than the refined grid point
        params = start
    names = spec.param_names
    se = {
        n: float("nan") if _at_bound(v, b) else float(s)
        for n, v, b, s in zip(names, params, spec.bounds, bse, strict=True)
    }
    p = spec.predict(params)
    obs = spec.observations
    loglik = float(spec.loglikeobs(params).sum())
    k, nobs = len(names), obs.n_problems
    return Fit(
        variant=spec.predictions.variant,
        experiment=obs.experiment,
        likelihood=spec.likelihood.name,
        params={n: float(v) for n, v in zip(names, params, strict=True)},
        se=se,
        loglik=loglik,
        aic=-2.0 * loglik + 2.0 * k,
        bic=-2.0 * loglik + np.log(nobs) * k,
        r=float(pearson_r(p, obs.value)),
        rmse=rmse(p, obs.value),
        problems=obs.problems,
        observed=obs.value,
        predicted=p,
        converged=bool(res.mle_retvals.get("converged", False)),
        results=res,
    )


@dataclass(frozen=True, eq=False)
class CrossValidation:
    """Leave-one-problem-out predictions: each problem predicted by a fit to all the others."""

    variant: str
    experiment: str
    problems: tuple[int, ...]
    predicted: np.ndarray
    betas: np.ndarray
    r: float
    rmse: float


def _around(grid: np.ndarray, value: float, points: int) -> np.ndarray:
    """A fine grid between the neighbours of ``value`` in ``grid``."""
    j = int(np.searchsorted(grid, value))
    lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    return np.linspace(lo, hi, points) if hi > lo else np.array([value])


def refine(spec: FitSpec, weights: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Maximise the weighted log-likelihood on a fine grid around a coarse grid point.

    One vectorised ``p_one`` call per lapse value instead of an optimiser's many scalar calls:
    the relative step in beta drops from about 7% to 0.5%.
    """
    obs, lik = spec.observations, spec.likelihood
    betas = _around(BETA_GRID, start[0], 33)
    lapses = _around(LAPSE_GRID, start[1], 9) if spec.fit_lapse else np.zeros(1)
    nuis = _around(lik.nuisance_grid(), start[-1], 17) if lik.nuisance else np.zeros(1)
    x = lik.features(obs.value, obs.n) * weights
    const = float((lik.constant(obs.value, obs.n) * weights).sum())
    best, best_ll = start, -np.inf
    for lapse in lapses:
        preds = spec.predictions.with_lapse(float(lapse)) if spec.fit_lapse else spec.predictions
        p = clip(preds.p_one(betas)[:, spec.columns])[:, None, :]
        ll = np.einsum("fi,fbhi->bh", x, lik.coefs(p, nuis[None, :, None])) + const
        b, h = np.unravel_index(int(np.argmax(ll)), ll.shape)
        if ll[b, h] > best_ll:
            best_ll = ll[b, h]
            best = np.array(
                [betas[b]]
                + ([lapse] if spec.fit_lapse else [])
                + ([nuis[h]] if lik.nuisance else [])
            )
    return best


def cross_validate(spec: FitSpec) -> CrossValidation:
    """Fit on all problems but one (grid, then :func:`refine`), predict the held-out one."""
    per_problem = spec.grid_loglik_obs()
    total = per_problem.sum(axis=1)
    n = spec.observations.n_problems
    predicted, betas = np.empty(n), np.empty(n)
    for i in range(n):
        keep = (np.arange(n) != i).astype(float)
        start = spec.grid_params[int(np.argmax(total - per_problem[:, i]))]
        params = refine(spec, keep, start)
        predicted[i] = spec.predict(params)[i]
        betas[i] = params[0]
    y = spec.observations.value
    return CrossValidation(
        variant=spec.predictions.variant,
        experiment=spec.observations.experiment,
        problems=spec.observations.problems,
        predicted=predicted,
        betas=betas,
        r=float(pearson_r(predicted, y)),
        rmse=rmse(predicted, y),
    )
