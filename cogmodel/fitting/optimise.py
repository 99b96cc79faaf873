"""Maximising a spec's (weighted) log-likelihood: a fine grid around a grid point (:func:`refine`,
the beta path) and scipy's bounded L-BFGS-B (:func:`optimise`, any free set).

Both serve the fit's start, its profiles and the cross-validation folds.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from cogmodel.fitting.likelihood import clip
from cogmodel.fitting.spec import BETA_GRID, LAPSE_GRID, FitSpec


def _around(grid: np.ndarray, value: float, points: int) -> np.ndarray:
    """A fine grid between the neighbours of ``value`` in ``grid``."""
    j = int(np.searchsorted(grid, value))
    lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    return np.linspace(lo, hi, points) if hi > lo else np.array([value])


def refine(spec: FitSpec, weights: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Maximise the weighted log-likelihood on a fine grid around a coarse grid point.

    One vectorised ``p_one`` call per lapse value instead of an optimiser's many scalar calls:
    the relative step in beta drops from about 7% to 0.5%. ``weights`` may be a matrix, one
    row per weighting with this start (cross-validation folds): the likelihood's coefficients
    on the fine grid are computed once, and the result has one row per weighting.
    """
    obs, lik = spec.observations, spec.likelihood
    rows = np.atleast_2d(weights)
    betas = _around(BETA_GRID, start[0], 33)
    lapses = _around(LAPSE_GRID, start[1], 9) if spec.fit_lapse else np.zeros(1)
    nuis = _around(lik.nuisance_grid(), start[-1], 17) if lik.nuisance else np.zeros(1)
    features, constant = lik.features(obs.value, obs.n), lik.constant(obs.value, obs.n)
    xs = [features * w for w in rows]
    consts = [float((constant * w).sum()) for w in rows]
    best = np.tile(np.asarray(start, dtype=float), (len(rows), 1))
    best_ll = np.full(len(rows), -np.inf)
    for lapse in lapses:
        at = float(lapse) if spec.fit_lapse else spec.rule_lapse
        p = clip(spec.p_beta(betas, at))[:, None, :]
        coefs = lik.coefs(p, nuis[None, :, None])
        for k, (x, const) in enumerate(zip(xs, consts, strict=True)):
            ll = np.einsum("fi,fbhi->bh", x, coefs) + const
            b, h = np.unravel_index(int(np.argmax(ll)), ll.shape)
            if ll[b, h] > best_ll[k]:
                best_ll[k] = ll[b, h]
                best[k] = (
                    [betas[b]]
                    + ([lapse] if spec.fit_lapse else [])
                    + ([nuis[h]] if lik.nuisance else [])
                )
    return best if np.ndim(weights) == 2 else best[0]


def optimise(spec: FitSpec, weights: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Maximise the weighted log-likelihood from ``start`` with scipy's bounded L-BFGS-B.

    A plain optimiser without statsmodels' results (no Hessian): for profiles and
    cross-validation, where only the maximum is wanted. Never ends worse than ``start``.
    """
    start = np.asarray(start, dtype=float)
    if start.size == 0:
        return start

    def nll(x: np.ndarray) -> float:
        return -float(spec.loglikeobs(x) @ weights)

    res = minimize(nll, start, method="L-BFGS-B", bounds=spec.bounds)
    return res.x if res.fun <= nll(start) else start


def maximum(spec: FitSpec, weights: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """The maximum of the (weighted) log-likelihood: best grid point, then :func:`optimise`."""
    w = np.ones(spec.observations.n_problems) if weights is None else weights
    start = spec.grid_params[int(np.argmax(spec.grid_loglik_obs() @ w))]
    params = optimise(spec, w, start)
    return params, float(spec.loglikeobs(params) @ w)
