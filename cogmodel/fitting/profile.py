"""Profile likelihoods and profile-likelihood intervals of a fit's free parameters.

The profile of a parameter theta is pl(x) = max over the other free parameters (and the
likelihood's nuisance parameter) of the log-likelihood with theta fixed at x. The 95% interval is
{x : 2 (ll_max - pl(x)) <= c} with c = 3.84, the 95% point of chi2(1) (likelihood-ratio test
inversion). Where the estimate lies on a bound of theta (beta = 0, lapse = 0, a surcharge of 0)
the chi2(1) reference does not hold: under the bound the likelihood-ratio statistic is a 50:50
mixture of chi2(0) and chi2(1) (Self & Liang, 1987, JASA 82:605), whose 95% point is 2.71. The
interval is then one-sided: it starts at the bound and ends where 2 (ll_max - pl(x)) = 2.71. An
interval that reaches the other bound without crossing ends there (the data do not rule it out).

Endpoints are found by Brent's method on pl(x) between the estimate and the bound (to 1e-5);
pl(x) is maximised with L-BFGS-B from the fit's estimates of the other parameters, or, along the
root search, from their values at the nearest x already profiled if those fit x better. A profile
with several local optima or crossings can therefore give an interval that is too short; plot
:func:`profile` to check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from cogmodel.fitting.optimise import maximum, optimise
from cogmodel.fitting.result import CRITICAL, CRITICAL_AT_BOUND, Fit
from cogmodel.fitting.spec import FitSpec

#: Points of a profile curve (:func:`profile`) unless told otherwise.
PROFILE_POINTS = 41


@dataclass(frozen=True, eq=False)
class Profile:
    """The profile log-likelihood of one parameter on a grid of its values, and its interval."""

    name: str
    values: np.ndarray
    loglik: np.ndarray
    estimate: float
    max_loglik: float
    interval: tuple[float, float]
    at_bound: bool


def _near(value: float, bound: float) -> bool:
    """The same tolerance as a fit's "at a bound" (its SE is then undefined)."""
    return bool(np.isclose(value, bound, atol=1e-6))


def profile_loglik(spec: FitSpec, name: str, value: float, fit: Fit | None = None) -> float:
    """pl(value): the log-likelihood maximised over every free parameter but ``name``.

    With ``fit``, the optimiser starts from the fit's estimates of the others (the usual warm
    start of a profile); without, from the best point of the sub-model's grid.
    """
    if fit is None:
        return maximum(spec.fixing(name, value))[1]
    return _maximise_others(spec, name, value, [_others(spec, name, fit)])[0]


def _others(spec: FitSpec, name: str, fit: Fit) -> np.ndarray:
    """The fit's estimates of every free parameter but ``name`` (and the nuisance)."""
    return np.array([fit.params[n] for n in spec.param_names if n != name], dtype=float)


def _maximise_others(
    spec: FitSpec, name: str, value: float, starts: list[np.ndarray]
) -> tuple[float, np.ndarray]:
    """pl(value) and where it is reached, by L-BFGS-B from the best of ``starts``."""
    sub = spec.fixing(name, value)
    start = max(starts, key=lambda s: float(sub.loglikeobs(s).sum()))
    params = optimise(sub, np.ones(spec.observations.n_problems), start)
    return float(sub.loglikeobs(params).sum()), params


def profile_interval(spec: FitSpec, fit: Fit, name: str) -> tuple[float, float]:
    """The profile-likelihood interval of free parameter ``name`` (see the module docstring).

    Along the root search each pl(x) starts from the better of the fit's estimates and the
    other parameters' values at the nearest x already profiled (a continuation: the optimiser
    then needs a few steps instead of a dozen).
    """
    lo, hi = spec.bounds[spec.param_names.index(name)]
    est = float(fit.params[name])
    ll_max = fit.loglik
    at_lower, at_upper = _near(est, lo), _near(est, hi)
    crit = CRITICAL_AT_BOUND if at_lower or at_upper else CRITICAL
    estimates = _others(spec, name, fit)
    seen: dict[float, tuple[float, np.ndarray]] = {}  # brentq evaluates the ends again

    def excess(x: float) -> float:
        if x not in seen:
            near = min(seen, key=lambda y: abs(y - x)) if seen else None
            starts = [estimates] + ([seen[near][1]] if near is not None else [])
            pl, at = _maximise_others(spec, name, x, starts)
            seen[x] = (2.0 * (ll_max - pl) - crit, at)
        return seen[x][0]

    def end(bound: float) -> float:
        if excess(bound) <= 0.0:  # the data do not exclude the bound
            return bound
        return float(brentq(excess, est, bound, xtol=1e-5, rtol=1e-5))

    return (lo if at_lower else end(lo), hi if at_upper else end(hi))


def profile(
    spec: FitSpec, fit: Fit, name: str, points: np.ndarray | int = PROFILE_POINTS
) -> Profile:
    """The profile of free parameter ``name`` at ``points`` (values, or how many in its bounds)."""
    if name not in spec.param_names or name == spec.likelihood.nuisance:
        raise ValueError(
            f"{name!r} is not a free model parameter of this fit; free: {', '.join(spec.free)}"
        )
    lo, hi = spec.bounds[spec.param_names.index(name)]
    values = np.linspace(lo, hi, points) if isinstance(points, int) else np.asarray(points, float)
    loglik = np.array([profile_loglik(spec, name, float(x), fit) for x in values])
    est = float(fit.params[name])
    return Profile(
        name=name,
        values=values,
        loglik=loglik,
        estimate=est,
        max_loglik=fit.loglik,
        interval=profile_interval(spec, fit, name),
        at_bound=_near(est, lo) or _near(est, hi),
    )
