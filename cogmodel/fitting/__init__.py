"""Stage 6: fit the temperature per variant and experiment, cross-validate, bootstrap, compare.

    from cogmodel.fitting import analyse
    result = analyse(predictions, load_human_data(), n_samples=10_000, seed=0)
    result.fits_table()
    print(result.summary())

Any declared parameters can be fitted, the rest fixed at the variant's values:

    spec = make_spec(predictions["full-efficient"], obs, free=("beta", "cost.fall"))
    f = fit(spec)
    print(f.summary())  # values, SEs, profile-likelihood intervals
    profile(spec, f, "cost.fall")  # the profile log-likelihood on a grid

The pieces are usable alone: :func:`make_spec` + :func:`fit` (one ML fit with a statsmodels
results object), :func:`cross_validate` (leave one problem out), :func:`draw` + :func:`refit`
(bootstrap), :func:`compare` and :func:`difference_test` (paired tests of a difference in r),
:func:`paper_protocol` (the paper's own protocol: beta = 1, no lapse, r and its tests) and
:func:`noise_ceiling` (the highest r the data allow).
"""

from cogmodel.fitting.analysis import (
    COMPARISON_COLUMNS,
    DEFAULT_COMPARISONS,
    FIT_COLUMNS,
    Analysis,
    HumanAgreement,
    analyse,
    check_data,
    comparison_pairs,
    fit_record,
)
from cogmodel.fitting.bootstrap import (
    BootstrapFit,
    Comparison,
    DifferenceTest,
    Resamples,
    compare,
    difference_test,
    draw,
    human_r,
    percentile_ci,
    refit,
)
from cogmodel.fitting.ceiling import NoiseCeiling, noise_ceiling
from cogmodel.fitting.crossval import CrossValidation, cross_validate
from cogmodel.fitting.data import Observations, experiments
from cogmodel.fitting.fit import ChoiceModel, fit
from cogmodel.fitting.likelihood import EPS, METHODS, BetaMean, Binomial, Gaussian, likelihood_for
from cogmodel.fitting.optimise import refine
from cogmodel.fitting.profile import Profile, profile, profile_interval
from cogmodel.fitting.protocol import PAPER_CLAIMS, PaperProtocol, paper_protocol
from cogmodel.fitting.result import Fit
from cogmodel.fitting.spec import BETA_GRID, BETA_MAX, FitSpec, Predictions, make_spec
from cogmodel.fitting.stats import pearson_r, rmse

__all__ = [
    "BETA_GRID",
    "BETA_MAX",
    "COMPARISON_COLUMNS",
    "DEFAULT_COMPARISONS",
    "EPS",
    "FIT_COLUMNS",
    "METHODS",
    "PAPER_CLAIMS",
    "Analysis",
    "BetaMean",
    "Binomial",
    "BootstrapFit",
    "ChoiceModel",
    "Comparison",
    "CrossValidation",
    "DifferenceTest",
    "Fit",
    "FitSpec",
    "Gaussian",
    "HumanAgreement",
    "NoiseCeiling",
    "Observations",
    "PaperProtocol",
    "Predictions",
    "Profile",
    "Resamples",
    "analyse",
    "check_data",
    "compare",
    "comparison_pairs",
    "cross_validate",
    "difference_test",
    "draw",
    "experiments",
    "fit",
    "fit_record",
    "human_r",
    "likelihood_for",
    "make_spec",
    "noise_ceiling",
    "paper_protocol",
    "pearson_r",
    "percentile_ci",
    "profile",
    "profile_interval",
    "refine",
    "refit",
    "rmse",
]
