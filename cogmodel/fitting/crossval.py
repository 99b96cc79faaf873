"""Leave-one-problem-out cross-validation: each problem predicted by a fit to all the others."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cogmodel.fitting.optimise import optimise, refine
from cogmodel.fitting.spec import FitSpec
from cogmodel.fitting.stats import pearson_r, rmse


@dataclass(frozen=True, eq=False)
class CrossValidation:
    """Leave-one-problem-out predictions: each problem predicted by a fit to all the others.

    ``held_out_loglik[i]`` is problem i's log-likelihood under the fit without it (the nuisance
    parameter fitted on the others too); ``loglik`` their sum, the out-of-sample score that
    needs no penalty for the number of parameters.
    """

    variant: str
    experiment: str
    problems: tuple[int, ...]
    predicted: np.ndarray
    betas: np.ndarray
    r: float
    rmse: float
    held_out_loglik: np.ndarray = field(default_factory=lambda: np.empty(0))

    @property
    def loglik(self) -> float:
        return float(self.held_out_loglik.sum())


def cross_validate(spec: FitSpec) -> CrossValidation:
    """Fit on all problems but one, predict the held-out one.

    Each fold starts from its best grid point, then :func:`~cogmodel.fitting.optimise.refine`
    (beta path) or bounded L-BFGS-B (:func:`~cogmodel.fitting.optimise.optimise`, any other
    free set).
    """
    per_problem = spec.grid_loglik_obs()
    total = per_problem.sum(axis=1)
    n = spec.observations.n_problems
    keep = 1.0 - np.eye(n)  # row i: the weights of fold i
    starts = np.argmax(total[:, None] - per_problem, axis=0)
    fitted = np.empty((n, spec.grid_params.shape[1]))
    for g in np.unique(starts):  # folds with the same start share refine's fine grid
        folds = np.flatnonzero(starts == g)
        start = spec.grid_params[g]
        if spec.beta_path:
            fitted[folds] = refine(spec, keep[folds], start)
        else:
            fitted[folds] = [optimise(spec, keep[i], start) for i in folds]
    predicted, betas, held_out = np.empty(n), np.empty(n), np.empty(n)
    for i, params in enumerate(fitted):
        predicted[i] = spec.predict(params)[i]
        held_out[i] = spec.loglikeobs(params)[i]
        betas[i] = params[0] if spec.beta_path else spec.beta_of(params)
    y = spec.observations.value
    return CrossValidation(
        variant=spec.predictions.variant,
        experiment=spec.observations.experiment,
        problems=spec.observations.problems,
        predicted=predicted,
        betas=betas,
        r=float(pearson_r(predicted, y)),
        rmse=rmse(predicted, y),
        held_out_loglik=held_out,
    )
