"""A maximum-likelihood fit's results (:class:`Fit`) and their statsmodels-style text tables.

statsmodels' own ``results.summary()`` does not fit these models: it reports "Df Model: 0" (there
are no regressors) and Wald intervals, value +- 1.96 SE, which cross a bound (beta = 0 gives
[-0.099, 0.099]). These tables print the profile-likelihood interval instead, which stops at the
bound, and no SE where the estimate lies on a bound (its SE is undefined there).

The intervals' level and critical values are defined here, with the results that carry them;
:mod:`cogmodel.fitting.profile` computes the intervals.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.special import gammaincinv


def chi2_1_quantile(q: float) -> float:
    """The q quantile of chi2(1): scipy.stats.chi2.ppf's own formula, 2 gammaincinv(1/2, q)
    (scipy.stats costs a second of import time)."""
    return float(2.0 * gammaincinv(0.5, q))


#: Interval level and the critical values of 2 ln LR: chi2(1) inside, chi-bar-square at a bound
#: (see :mod:`cogmodel.fitting.profile`).
LEVEL = 0.95
CRITICAL = chi2_1_quantile(LEVEL)
CRITICAL_AT_BOUND = chi2_1_quantile(2.0 * LEVEL - 1.0)

WIDTH = 78
DASH = "\u2014"


@dataclass(frozen=True, eq=False)
class Fit:
    """The maximum-likelihood fit of one variant to one experiment, and how it was made.

    ``params``, ``se`` and ``bounds`` are keyed by short name (``beta``, ``lapse``,
    ``cost.fall``, the nuisance); ``intervals`` holds the profile-likelihood interval of each
    free model parameter (:mod:`cogmodel.fitting.profile`); ``fixed`` the values of the other
    declared parameters; ``model`` the variant's :meth:`~cogmodel.model.variants.Variant.describe`
    (empty if the predictions do not carry their variant).
    """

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
    free: tuple[str, ...] = ("choice.beta",)
    fixed: dict[str, float] = field(default_factory=dict)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    intervals: dict[str, tuple[float, float]] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    grid: str = ""
    optimizer: str = ""
    model: str = ""

    @property
    def beta(self) -> float:
        """The fitted beta, or the fixed one when beta was not free."""
        return self.params.get("beta", self.fixed.get("beta", float("nan")))

    @property
    def beta_ci(self) -> tuple[float, float]:
        """The profile-likelihood interval of beta (NaN when beta was not free)."""
        return self.intervals.get("beta", (float("nan"), float("nan")))

    def summary(self) -> str:
        """A statsmodels-style table: header, then each parameter's value, SE and profile CI."""
        return fit_summary(self)

    @property
    def lapse(self) -> float:
        return self.params.get("lapse", float("nan"))


def _num(x: float, digits: int = 4) -> str:
    return DASH if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _pairs(rows: Iterable[tuple[str, str, str, str]]) -> list[str]:
    """Two key: value columns per line, as in a statsmodels header."""
    return [f"{a + ':':<17}{b:<22}{c + ':':<19}{d}".rstrip() for a, b, c, d in rows]


def _wrapped(label: str, text: str) -> list[str]:
    lines = textwrap.wrap(text, WIDTH - 17) or [""]
    return [f"{label + ':':<17}{lines[0]}"] + [" " * 17 + line for line in lines[1:]]


def _fixed(values: dict[str, float]) -> str:
    return ", ".join(f"{n} = {v:g}" for n, v in values.items()) or "none"


def fit_summary(fit: Fit) -> str:
    """The full table of one fit (:meth:`Fit.summary`)."""
    k = len(fit.params)
    title = f"Maximum-likelihood fit: {fit.variant} / {fit.experiment}"
    head = _pairs(
        [
            ("Variant", fit.variant, "Likelihood", fit.likelihood),
            ("Experiment", fit.experiment, "No. observations", str(len(fit.problems))),
            ("Log-likelihood", f"{fit.loglik:.3f}", "Parameters (k)", str(k)),
            ("AIC", f"{fit.aic:.3f}", "BIC", f"{fit.bic:.3f}"),
            (
                "Converged",
                "yes" if fit.converged else "NO",
                "r / RMSE",
                f"{fit.r:.3f} / {fit.rmse:.3f}",
            ),
        ]
    )
    head += _wrapped("Optimizer", fit.optimizer)
    head += _wrapped("Start grid", fit.grid)
    head += _wrapped("Fixed", _fixed(fit.fixed))
    if fit.model:
        head += _wrapped("Model", fit.model)
    cols = f"{'':<16}{'coef':>10}{'std err':>10}{'[95% profile CI]':>24}{'bounds':>12}  unit"
    rows = []
    for name, value in fit.params.items():
        lo, hi = fit.intervals.get(name, (math.nan, math.nan))
        ci = f"{_num(lo):>10}  {_num(hi):>10}" if name in fit.intervals else f"{DASH:>22}"
        b = fit.bounds.get(name)
        bounds = f"[{b[0]:.3g}, {b[1]:.3g}]" if b else ""
        se = _num(fit.se.get(name, math.nan))
        unit = fit.units.get(name, "")
        rows.append(f"{name:<16}{_num(value):>10}{se:>10}  {ci}{bounds:>12}  {unit}".rstrip())
    notes = textwrap.wrap(
        f"Profile-likelihood intervals: 2 ln LR <= {CRITICAL:.2f} (chi2(1), 95%). An estimate on "
        f"a bound has no SE ({DASH}) and a one-sided interval from the bound, cut at "
        f"{CRITICAL_AT_BOUND:.2f} (50:50 chi-bar-square mixture, Self & Liang 1987). The "
        "likelihood's nuisance parameter is not profiled.",
        WIDTH,
    )
    bar, rule = "=" * WIDTH, "-" * WIDTH
    return "\n".join([title.center(WIDTH), bar, *head, bar, cols, rule, *rows, bar, *notes])


def analysis_summary(fits: Iterable[Fit]) -> str:
    """One line per fit: free parameters with their profile intervals, fit statistics."""
    header = (
        f"{'variant':<24}{'experiment':<12}{'lik':<9}{'n':>3}  "
        f"{'loglik':>10}{'AIC':>9}{'BIC':>9}{'r':>7}  free parameters [95% profile CI]"
    )
    lines = [header, "-" * len(header)]
    for f in fits:
        free = []
        for name in f.intervals or {n: None for n in f.params if n in f.units}:
            lo, hi = f.intervals.get(name, (math.nan, math.nan))
            free.append(f"{name} {_num(f.params[name], 3)} [{_num(lo, 3)}, {_num(hi, 3)}]")
        lines.append(
            f"{f.variant:<24}{f.experiment:<12}{f.likelihood:<9}{len(f.problems):>3}  "
            f"{f.loglik:>10.2f}{f.aic:>9.2f}{f.bic:>9.2f}{f.r:>7.3f}  {'; '.join(free) or 'none'}"
        )
    return "\n".join(lines)
