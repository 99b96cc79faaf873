"""statsmodels-style text summaries of fits: one fit in full, or every fit of an analysis compactly.

statsmodels' own ``results.summary()`` does not fit these models: it reports "Df Model: 0" (there
are no regressors) and Wald intervals, value +- 1.96 SE, which cross a bound (beta = 0 gives
[-0.099, 0.099]). These tables print the profile-likelihood interval instead, which stops at the
bound, and no SE where the estimate lies on a bound (its SE is undefined there).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterable
from typing import TYPE_CHECKING

from cogmodel.fitting.profile import CRITICAL, CRITICAL_AT_BOUND

if TYPE_CHECKING:
    from cogmodel.fitting.fit import Fit

WIDTH = 78
DASH = "\u2014"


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
    """The full table of one fit (see :meth:`cogmodel.fitting.fit.Fit.summary`)."""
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
