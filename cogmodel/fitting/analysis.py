"""The whole model comparison: fits, cross-validation, bootstrap CIs and paired comparisons.

:func:`analyse` takes each variant's predictions and the human data and returns an
:class:`Analysis`, whose ``*_table`` methods give the tables the reports print (and their CSV
twins). Everything random comes from one seed.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace

import numpy as np
import pandas as pd
import scipy
import statsmodels

from cogmodel.cache import Cache, canonical, code_fingerprint, content_key
from cogmodel.errors import DataFileError
from cogmodel.fitting.blas import one_blas_thread
from cogmodel.fitting.bootstrap import (
    BootstrapFit,
    Comparison,
    Resamples,
    compare,
    draw,
    human_r,
    percentile_ci,
    refit,
)
from cogmodel.fitting.ceiling import NoiseCeiling, noise_ceiling
from cogmodel.fitting.crossval import CrossValidation, cross_validate
from cogmodel.fitting.data import Observations, columns_for, experiments
from cogmodel.fitting.fit import fit
from cogmodel.fitting.protocol import PaperProtocol, paper_protocol
from cogmodel.fitting.result import Fit, analysis_summary
from cogmodel.fitting.spec import FitSpec, Predictions, make_spec
from cogmodel.fitting.stats import pearson_r
from cogmodel.processes import cached_or_computed

#: Fewer problems than this and the report and the CLI flag the data as small: at n = 10 the 95%
#: Fisher-z interval of an r of .7 (the paper's size of effect) is [.13, .92], at n = 8
#: [-.01, .94]; below 10 such an r can hardly be told from none, let alone from another r.
MIN_PROBLEMS = 10
#: A bootstrap whose r is undefined (constant predictions or data) in more than this share of
#: resamples is flagged: the percentile intervals leave those resamples out, so they describe
#: only the resamples in which the variant happened to vary.
MAX_UNDEFINED_SHARE = 0.01

#: Paired comparisons the paper's argument rests on (variant a is expected to do better):
#: the full efficient model against the other three paper models, DART against pymunk physics,
#: and the effort cost against the f cost. Pairs whose variants were not run are skipped.
DEFAULT_COMPARISONS: tuple[tuple[str, str], ...] = (
    ("full-efficient", "symbolic"),
    ("full-efficient", "symbolic-efficient"),
    ("full-efficient", "full"),
    ("full-efficient", "full-efficient-pymunk"),
    ("full", "full-pymunk"),
    ("effort-efficient", "full-efficient"),
    ("effort", "full"),
)

FIT_COLUMNS = (
    "variant",
    "experiment",
    "beta",
    "loglik",
    "aic",
    "bic",
    "r",
    "r_ci_low",
    "r_ci_high",
    "cv_r",
    "rmse",
    "cv_rmse",
    "beta_se",
    "lapse",
    "likelihood",
    "n_problems",
    # how each fit was made (appended, so the columns above keep their places)
    "free",
    "fixed",
    "bounds",
    "beta_ci_low",
    "beta_ci_high",
    "optimizer",
    # issue 16: the lapse's interval, the out-of-sample log-likelihood, the noise ceiling and the
    # fit without a lapse (NaN when the analysis ran without the lapse)
    "lapse_ci_low",
    "lapse_ci_high",
    "cv_loglik",
    "noise_ceiling",
    "beta_no_lapse",
    "loglik_no_lapse",
    "aic_no_lapse",
    "bic_no_lapse",
    "r_no_lapse",
    "cv_r_no_lapse",
    "cv_loglik_no_lapse",
)
#: comparisons.csv: the fields of :class:`~cogmodel.fitting.bootstrap.Comparison`, in order.
COMPARISON_COLUMNS = tuple(f.name for f in fields(Comparison))


@dataclass(frozen=True)
class HumanAgreement:
    """Correlation between two experiments' data (the paper's r = .73), with a bootstrap CI."""

    experiment_a: str
    experiment_b: str
    n_problems: int
    r: float
    ci_low: float
    ci_high: float


@dataclass(frozen=True, eq=False)
class Analysis:
    """Results of :func:`analyse`, keyed by (variant, experiment) in run order."""

    experiments: dict[str, Observations]
    fits: dict[tuple[str, str], Fit]
    cv: dict[tuple[str, str], CrossValidation]
    boot: dict[tuple[str, str], BootstrapFit]
    comparisons: tuple[Comparison, ...]
    human: tuple[HumanAgreement, ...]
    n_samples: int
    seed: int
    method: str
    participants_resampled: tuple[str, ...]
    #: Whether every fit has a free lapse (the default); then ``no_lapse`` and ``cv_no_lapse``
    #: hold the same fits with the lapse fixed at 0.
    lapse: bool = False
    no_lapse: dict[tuple[str, str], Fit] = field(default_factory=dict)
    cv_no_lapse: dict[tuple[str, str], CrossValidation] = field(default_factory=dict)
    ceilings: dict[str, NoiseCeiling] = field(default_factory=dict)
    protocol: PaperProtocol | None = None

    @property
    def variants(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(v for v, _ in self.fits))

    def best(self, experiment: str) -> Fit:
        """The variant with the lowest AIC on an experiment (ties: the first in run order)."""
        fits = [f for (_, e), f in self.fits.items() if e == experiment]
        return min(fits, key=lambda f: f.aic)

    def best_cv(self, experiment: str) -> Fit:
        """The variant with the highest cross-validated log-likelihood on an experiment (the
        primary comparison; ties: the first in run order)."""
        keys = [k for k in self.fits if k[1] == experiment]
        return self.fits[max(keys, key=lambda k: self.cv[k].loglik)]

    def warnings(self) -> list[str]:
        """Why the numbers may not carry weight: too few problems, or bootstraps whose r is
        undefined in many resamples (:data:`MIN_PROBLEMS`, :data:`MAX_UNDEFINED_SHARE`)."""
        out = [
            f"`{e}` has {obs.n_problems} problems, fewer than {MIN_PROBLEMS}: its r and their "
            "differences are too uncertain to rank variants"
            for e, obs in self.experiments.items()
            if obs.n_problems < MIN_PROBLEMS
        ]
        shares = {f"{v}/{e}": float(np.mean(~np.isfinite(b.r))) for (v, e), b in self.boot.items()}
        if self.protocol is not None:
            shares |= {
                f"{r.variant}/{r.experiment} (paper protocol)": r.n_undefined / self.n_samples
                for r in self.protocol.rows
            }
        flagged = [f"{k} {s:.0%}" for k, s in shares.items() if s > MAX_UNDEFINED_SHARE]
        if flagged:
            out.append(
                f"r is undefined in more than {MAX_UNDEFINED_SHARE:.0%} of the bootstrap "
                "resamples (constant predictions or data; left out of the intervals) for "
                + ", ".join(flagged)
            )
        return out

    def fits_table(self) -> pd.DataFrame:
        rows = []
        for key, f in self.fits.items():
            lo, hi = self.boot[key].ci()
            rows.append(
                {
                    "variant": f.variant,
                    "experiment": f.experiment,
                    "beta": f.beta,
                    "loglik": f.loglik,
                    "aic": f.aic,
                    "bic": f.bic,
                    "r": f.r,
                    "r_ci_low": lo,
                    "r_ci_high": hi,
                    "cv_r": self.cv[key].r,
                    "rmse": f.rmse,
                    "cv_rmse": self.cv[key].rmse,
                    "beta_se": f.se["beta"],
                    "lapse": f.lapse,
                    "likelihood": f.likelihood,
                    "n_problems": len(f.problems),
                    **fit_record(f),
                    **self._lapse_columns(key),
                }
            )
        return pd.DataFrame(rows, columns=list(FIT_COLUMNS))

    def _lapse_columns(self, key: tuple[str, str]) -> dict[str, float]:
        f, nan = self.fits[key], float("nan")
        lo, hi = f.intervals.get("lapse", (nan, nan))
        plain, plain_cv = self.no_lapse.get(key), self.cv_no_lapse.get(key)
        ceiling = self.ceilings.get(key[1])
        return {
            "lapse_ci_low": lo,
            "lapse_ci_high": hi,
            "cv_loglik": self.cv[key].loglik,
            "noise_ceiling": ceiling.r if ceiling else nan,
            "beta_no_lapse": plain.beta if plain else nan,
            "loglik_no_lapse": plain.loglik if plain else nan,
            "aic_no_lapse": plain.aic if plain else nan,
            "bic_no_lapse": plain.bic if plain else nan,
            "r_no_lapse": plain.r if plain else nan,
            "cv_r_no_lapse": plain_cv.r if plain_cv else nan,
            "cv_loglik_no_lapse": plain_cv.loglik if plain_cv else nan,
        }

    def summary(self) -> str:
        """A compact text table of every fit (see :meth:`Fit.summary` for one in full)."""
        return analysis_summary(self.fits.values())

    def comparisons_table(self) -> pd.DataFrame:
        rows = [c.__dict__ for c in self.comparisons]
        return pd.DataFrame(rows, columns=list(COMPARISON_COLUMNS))

    def ceilings_table(self) -> pd.DataFrame:
        """noise_ceilings.csv: one row per experiment."""
        rows = [
            {
                "experiment": c.experiment,
                "noise_ceiling": c.r,
                "reliability": c.reliability,
                "method": c.method,
                "lower_bound": c.lower_bound,
                "description": c.description,
            }
            for c in self.ceilings.values()
        ]
        columns = ["experiment", "noise_ceiling", "reliability", "method", "lower_bound"]
        return pd.DataFrame(rows, columns=[*columns, "description"])

    def human_table(self) -> pd.DataFrame:
        return pd.DataFrame([h.__dict__ for h in self.human])

    def predictions_table(self) -> pd.DataFrame:
        """Per problem and experiment: the data, and each variant's fitted and CV prediction."""
        rows = []
        for (variant, exp), f in self.fits.items():
            obs = self.experiments[exp]
            cv = self.cv[variant, exp]
            for j, problem in enumerate(obs.problems):
                rows.append(
                    {
                        "problem": problem,
                        "experiment": exp,
                        "observed": obs.value[j],
                        "n": int(obs.n[j]),
                        "variant": variant,
                        "beta": f.beta,
                        "predicted": f.predicted[j],
                        "cv_predicted": cv.predicted[j],
                    }
                )
        return pd.DataFrame(rows).sort_values(["experiment", "problem"], kind="stable")


def fit_record(f: Fit) -> dict[str, object]:
    """How a fit was made, as fits.csv states it: free and fixed parameters, bounds, beta's
    profile-likelihood interval and the optimizer."""
    lo, hi = f.beta_ci
    return {
        "free": " ".join(f.intervals or [n for n in f.params if n in f.units]),
        "fixed": " ".join(f"{n}={v:g}" for n, v in f.fixed.items()),
        "bounds": "; ".join(f"{n} [{a:g}, {b:g}]" for n, (a, b) in f.bounds.items()),
        "beta_ci_low": lo,
        "beta_ci_high": hi,
        "optimizer": f.optimizer,
    }


def check_data(predictions: Mapping[str, Predictions], data: pd.DataFrame) -> None:
    """Every observed problem must be predicted by every variant (before any computing)."""
    wanted = sorted(set(data["problem"]))
    for name, preds in predictions.items():
        columns_for(preds.problems, wanted, f"the predictions of variant {name}")


def comparison_pairs(
    variants: Iterable[str], pairs: Sequence[tuple[str, str]] = DEFAULT_COMPARISONS
) -> list[tuple[str, str]]:
    """The pairs whose two variants are both present."""
    have = set(variants)
    return [(a, b) for a, b in pairs if a in have and b in have]


@dataclass(frozen=True, eq=False)
class FitUnit:
    """What :func:`analyse` computes for one variant and experiment (the unit it caches)."""

    fit: Fit
    cv: CrossValidation
    boot: BootstrapFit
    no_lapse: Fit | None
    cv_no_lapse: CrossValidation | None


def fit_unit(spec: FitSpec, plain: FitSpec | None, samples: Resamples) -> FitUnit:
    """Fit (with intervals), cross-validate and bootstrap ``spec``; fit and cross-validate
    ``plain`` (the fit without a lapse) if given. The fits drop statsmodels' results object,
    which holds the spec and its caches and nothing the tables read."""
    return FitUnit(
        fit=replace(fit(spec), results=None),
        cv=cross_validate(spec),
        boot=refit(spec, samples),
        no_lapse=None if plain is None else replace(fit(plain, intervals=False), results=None),
        cv_no_lapse=None if plain is None else cross_validate(plain),
    )


@one_blas_thread()
def _unit_of(samples: Resamples, work: tuple[FitSpec, FitSpec | None]) -> FitUnit:
    """:func:`fit_unit` of a spec and its spec without a lapse, in a process of
    :func:`~cogmodel.processes.cached_or_computed`."""
    return fit_unit(*work, samples)


def fitting_code(*modules: str) -> str:
    """The code behind cached fits: cogmodel's fitting and model source (and ``modules``) and
    the versions of the numerical libraries (another scipy's L-BFGS-B may end elsewhere)."""
    versions = " ".join(f"{m.__name__} {m.__version__}" for m in (np, scipy, statsmodels))
    return code_fingerprint("cogmodel.fitting", "cogmodel.model", *modules) + versions


def prediction_content(p: Predictions) -> tuple:
    """Everything of a variant's predictions that its fits depend on, for a cache key."""
    return (p.variant, p.problems, p.solutions, p.rule, getattr(p, "model", None))


@one_blas_thread()
def analyse(
    predictions: Mapping[str, Predictions],
    data: pd.DataFrame,
    *,
    n_samples: int = 10_000,
    seed: int = 0,
    method: str = "ml",
    lapse: bool = True,
    comparisons: Sequence[tuple[str, str]] = DEFAULT_COMPARISONS,
    participants: bool = True,
    progress: bool = False,
    cache: Cache | None = None,
    n_jobs: int = 1,
) -> Analysis:
    """Fit every variant to every experiment, cross-validate, bootstrap and compare.

    ``data`` is a frame from :func:`cogmodel.humandata.load_human_data`. ``lapse`` (default)
    gives every fit a free lapse in [0, LAPSE_MAX] and keeps the fit with the lapse fixed at 0
    beside it (``no_lapse``); False fits a lapse only for variants whose rule has one. Why the
    default: a variant with no surviving one-hand (or two-hand) solution predicts exactly 0 (or 1),
    and its likelihood is then decided by the clipping constant EPS, not by the model; a lapse
    makes every likelihood a property of the model. The argument does not look at any fit.
    ``participants`` resamples participants as well as problems when the data has one row per
    participant. The paper's protocol (:func:`~cogmodel.fitting.protocol.paper_protocol`) runs
    on the same resamples. With ``cache``, each variant and experiment's fits, cross-validations
    and bootstrap come from the disk cache when the predictions, the data, the settings and the
    fitting code are the same as when they were stored (:func:`fit_unit`). ``n_jobs`` processes
    (-1: one per core) compute the fits the cache does not hold; the results do not depend on it.
    """
    if not predictions:
        raise DataFileError("no variants to fit")
    misnamed = [k for k, v in predictions.items() if k != v.variant]
    if misnamed:
        raise ValueError(f"predictions keyed by a name other than their variant's: {misnamed}")
    check_data(predictions, data)
    exps = experiments(data)
    keys = [(v, e) for v in predictions for e in exps]
    specs = {
        (v, e): make_spec(predictions[v], exps[e], method=method, fit_lapse=True if lapse else None)
        for v, e in keys
    }
    plain_specs = {
        (v, e): make_spec(predictions[v].with_lapse(0.0), exps[e], method=method, fit_lapse=False)
        for v, e in (keys if lapse else ())
    }
    samples = draw(exps, n_samples=n_samples, seed=seed, participants=participants)
    settings = (canonical(exps), n_samples, seed, participants, method, lapse)
    stored = {}  # key -> cache key, for a cache that is used
    if cache is not None and cache.enabled:
        code = fitting_code()
        for k in keys:
            inputs = (prediction_content(predictions[k[0]]), k[1], settings)
            stored[k] = content_key("analysis-fits", inputs, code)
    units = cached_or_computed(
        _unit_of,
        samples,
        {k: (specs[k], plain_specs.get(k)) for k in keys},
        cache=cache,
        cache_keys=stored,
        # the largest start grids first (a rating fit's is 41 times a count's)
        size=lambda k: specs[k].grid_size,
        n_jobs=n_jobs,
        desc="fit, cross-validate, bootstrap",
        progress=progress,
    )
    fits = {k: u.fit for k, u in units.items()}
    cvs = {k: u.cv for k, u in units.items()}
    boots = {k: u.boot for k, u in units.items()}
    no_lapse = {k: u.no_lapse for k, u in units.items() if u.no_lapse is not None}
    cv_no_lapse = {k: u.cv_no_lapse for k, u in units.items() if u.cv_no_lapse is not None}
    pairs = comparison_pairs(predictions, comparisons)
    tests = tuple(
        compare(boots[a, e], boots[b, e], fits[a, e].r, fits[b, e].r)
        for e in exps
        for a, b in pairs
    )
    names = list(exps)
    human = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            common = [p for p in exps[a].problems if p in set(exps[b].problems)]
            if len(common) < 3:
                continue
            ia = columns_for(exps[a].problems, common)
            ib = columns_for(exps[b].problems, common)
            lo, hi = percentile_ci(human_r(exps[a], exps[b], samples))
            r = float(pearson_r(exps[a].value[ia], exps[b].value[ib]))
            human.append(HumanAgreement(a, b, len(common), r, lo, hi))
    return Analysis(
        experiments=exps,
        fits=fits,
        cv=cvs,
        boot=boots,
        comparisons=tests,
        human=tuple(human),
        n_samples=n_samples,
        seed=seed,
        method=method,
        participants_resampled=tuple(samples.values),
        lapse=lapse,
        no_lapse=no_lapse,
        cv_no_lapse=cv_no_lapse,
        ceilings={e: noise_ceiling(obs, seed=seed) for e, obs in exps.items()},
        protocol=paper_protocol(predictions, data, samples=samples),
    )
