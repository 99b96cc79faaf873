"""Maximum-likelihood fits of any declared parameters of a variant, per variant and experiment.

A fit starts from the best point of its spec's parameter grid (the same grid the bootstrap uses,
so a multi-modal likelihood cannot trap the optimiser in a poor local optimum; on the beta path
refined on a fine grid, :func:`~cogmodel.fitting.optimise.refine`), then a statsmodels
:class:`~statsmodels.base.model.GenericLikelihoodModel` refines it with scipy's bounded
L-BFGS-B and supplies the log-likelihood, AIC, BIC and standard errors (numerical Hessian). The
nuisance parameter of the likelihood (beta precision, Gaussian sigma) counts as a parameter in
AIC and BIC. Each free parameter also gets a profile-likelihood interval
(:mod:`cogmodel.fitting.profile`), which respects its bounds where the SE cannot.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
from statsmodels.base.model import GenericLikelihoodModel

from cogmodel.fitting.optimise import refine
from cogmodel.fitting.profile import profile_interval
from cogmodel.fitting.result import Fit
from cogmodel.fitting.spec import FitSpec
from cogmodel.fitting.stats import pearson_r, rmse
from cogmodel.model.parameters import short


class ChoiceModel(GenericLikelihoodModel):
    """statsmodels' view of a :class:`FitSpec`: one observation per problem."""

    def __init__(self, spec: FitSpec) -> None:
        self.spec = spec
        super().__init__(spec.observations.value, extra_params_names=list(spec.param_names))

    def loglikeobs(self, params: np.ndarray) -> np.ndarray:
        return self.spec.loglikeobs(np.asarray(params, dtype=float))


def _at_bound(value: float, bounds: tuple[float, float]) -> bool:
    return bool(np.isclose(value, bounds[0], atol=1e-6) or np.isclose(value, bounds[1], atol=1e-6))


def _locates(value: float, bounds: tuple[float, float], se: float) -> bool:
    """Whether an SE means something: not at a bound (the Hessian there is one-sided) and no
    wider than the parameter's whole range. A wider one comes from a flat likelihood, whose
    numerical Hessian's sign is noise: on Exp 1 the two symbolic variants' beta (one fit, 17.25
    in [0, 50]) read an SE of 35334.6 in one and none in the other, and which one flipped
    across CPUs; the profile interval, the whole range, says what the data say."""
    return not _at_bound(value, bounds) and bool(se <= bounds[1] - bounds[0])


def fit(spec: FitSpec, intervals: bool = True) -> Fit:
    """Maximum-likelihood fit: grid (and :func:`refine` on the beta path), then statsmodels
    (scipy L-BFGS-B, bounded); ``intervals`` adds each free parameter's profile interval."""
    grid = spec.grid_loglik_obs().sum(axis=1)
    if spec.beta_path:
        ones = np.ones(spec.observations.n_problems)
        start = refine(spec, ones, spec.grid_params[np.argmax(grid)])
    else:
        start = spec.grid_params[np.argmax(grid)]
    if start.size == 0:  # nothing to fit: the likelihood at the fixed values
        res, bse, params = None, np.empty(0), start
    else:
        model = ChoiceModel(spec)
        with warnings.catch_warnings():
            # statsmodels warns about df bookkeeping without exog and about singular Hessians at
            # a bound; both are handled below (SEs at a bound are reported as NaN).
            warnings.simplefilter("ignore")
            res = model.fit(start_params=start, method="lbfgs", bounds=spec.bounds, disp=0)
            bse = np.asarray(res.bse, dtype=float)
        params = np.asarray(res.params, dtype=float)
        if res.llf < spec.loglikeobs(start).sum():  # never end worse than the refined grid point
            params = start
    names = spec.param_names
    se = {
        n: float(s) if _locates(v, b, s) else float("nan")
        for n, v, b, s in zip(names, params, spec.bounds, bse, strict=True)
    }
    p = spec.predict(params)
    obs = spec.observations
    loglik = float(spec.loglikeobs(params).sum())
    k, nobs = len(names), obs.n_problems
    declared = spec.declared
    result = Fit(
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
        converged=True if res is None else bool(res.mle_retvals.get("converged", False)),
        results=res,
        free=spec.free or (),
        fixed=spec.fixed,
        bounds=dict(zip(names, spec.bounds, strict=True)),
        units={short(n): declared[n].unit for n in spec.free or ()},
        grid=spec.describe_grid(),
        optimizer=spec.optimizer if res is not None else "none (no free parameter)",
        model=_describe_model(spec, params),
    )
    if not intervals:
        return result
    cis = {short(n): profile_interval(spec, result, short(n)) for n in spec.free or ()}
    return replace(result, intervals=cis)


def _describe_model(spec: FitSpec, params: np.ndarray) -> str:
    """The fitted variant's description: its parts with the free parameters at their estimates."""
    model = getattr(spec.predictions, "model", None)
    if model is None:
        return ""
    fitted = {
        n: float(np.clip(v, *spec._bound(n))) for n, v in zip(spec.free or (), params, strict=False)
    }
    return model.with_values(fitted).describe()
