"""Fits of declared parameters: any free subset, profile intervals at bounds, beta path unchanged.

The paper-data tests use the full-efficient predictions of the paper's problems (cached on disk
after one run of ``cogmodel reproduce`` or of this module, about 1.5 min cold on 2 cores).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from test_fitting import TRUE_BETA, binomial_data, rating_data, toy_predictions

from cogmodel.errors import CogmodelError
from cogmodel.fitting import (
    Observations,
    analyse,
    cross_validate,
    draw,
    experiments,
    fit,
    make_spec,
    profile,
    refit,
)
from cogmodel.fitting.profile import CRITICAL, CRITICAL_AT_BOUND
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.scene import load_problems
from cogmodel.variants import FULL_EFFICIENT, VariantPredictions, run_model

#: The tests on the paper's own predictions: a cold full-efficient prediction of all 34 problems
#: (several minutes on 2 cores since effort is the best over every start and both hand
#: assignments, issue 15), so they run with the slow tests.
PAPER_PREDICTIONS = pytest.mark.slow


@pytest.fixture(scope="module")
def paper() -> tuple[VariantPredictions, dict[str, Observations]]:
    problem_set = load_problems()
    preds = run_model(problem_set.problems, [FULL_EFFICIENT], n_jobs=2).predictions
    return preds[FULL_EFFICIENT.name], experiments(load_human_data(DEFAULT_DATA, problem_set))


@PAPER_PREDICTIONS
def test_fit_fall_and_beta_on_the_paper_data(paper):
    preds, exps = paper
    for obs in exps.values():
        beta_only = fit(make_spec(preds, obs))
        both = fit(make_spec(preds, obs, free=("beta", "cost.fall")))
        assert both.converged
        assert both.free == ("choice.beta", "cost.fall")
        assert 0.0 <= both.params["cost.fall"] <= 5.0 and 0.0 <= both.beta <= 50.0
        assert both.loglik >= beta_only.loglik - 1e-9
        assert both.aic == pytest.approx(-2 * both.loglik + 2 * len(both.params))
        assert both.fixed == {"cost.multi_block": 0.5, "lapse": 0.0}
        lo, hi = both.intervals["cost.fall"]
        assert 0.0 <= lo <= both.params["cost.fall"] <= hi <= 5.0
        assert "fall=" in both.model and "cost.fall" in both.summary()


@PAPER_PREDICTIONS
def test_fixed_values_and_names_are_checked(paper):
    preds, exps = paper
    obs = exps["physical"]
    stricter = preds.with_values({"cost.fall": 3.0, "cost.multi_block": 1.0})
    f = fit(make_spec(stricter, obs, free=("cost.fall",)), intervals=False)
    assert f.fixed == {"beta": 1.0, "cost.multi_block": 1.0, "lapse": 0.0}
    assert "beta" not in f.params and f.beta == 1.0
    with pytest.raises(CogmodelError, match=r"cost\.multi_block, cost\.fall"):
        make_spec(preds, obs, free=("beta", "cost.falls"))
    with pytest.raises(CogmodelError, match="outside its bounds"):
        preds.with_values({"cost.fall": -1.0})


@PAPER_PREDICTIONS
def test_parameter_recovery_of_beta_and_fall(paper):
    """Simulate 2000 people per problem at beta = 1, fall = 2 on the real outcomes; recover both."""
    preds, _ = paper
    truth = preds.with_values({"beta": 1.0, "cost.fall": 2.0})
    p = truth.p_one()[0]
    n = 2000.0
    k = np.random.default_rng(0).binomial(int(n), p)
    obs = Observations("sim", "binomial", preds.problems, k / n, np.full(p.size, n))
    f = fit(make_spec(preds, obs, free=("beta", "cost.fall")))
    assert f.converged
    assert abs(f.beta - 1.0) < 0.05 and abs(f.params["cost.fall"] - 2.0) < 0.25
    for name, true in (("beta", 1.0), ("cost.fall", 2.0)):
        lo, hi = f.intervals[name]
        assert lo < true < hi
        assert abs(f.params[name] - true) < 3 * f.se[name]
    # the fitted model re-scores the outcomes: its predictions are those of the truth's neighbour
    assert np.allclose(f.predicted, p, atol=0.02)
    # cross-validation and the bootstrap run on the general path too
    cv = cross_validate(make_spec(preds, obs, free=("beta", "cost.fall")))
    assert cv.r > 0.95
    boot = refit(make_spec(preds, obs, free=("beta", "cost.fall")), draw({"sim": obs}, 20))
    assert np.all(np.abs(boot.beta - 1.0) < 0.5)


@PAPER_PREDICTIONS
def test_profile_interval_at_the_beta_bound_is_one_sided(paper):
    preds, exps = paper
    spec = make_spec(preds, exps["physical"])
    f = fit(spec)
    assert f.beta == 0.0 and math.isnan(f.se["beta"])  # the paper data prefer beta = 0 here
    lo, hi = f.intervals["beta"]
    assert lo == 0.0 and 0.0 < hi < 1.0
    # the upper end is where 2 ln LR reaches the chi-bar-square critical value 2.71
    pl = profile(spec, f, "beta", points=np.array([hi]))
    assert 2 * (f.loglik - pl.loglik[0]) == pytest.approx(CRITICAL_AT_BOUND, abs=1e-3)
    text = f.summary()
    assert "Df Model" not in text and "\u2014" in text
    assert f"{0.0:.4f}      {hi:.4f}" in text
    assert f.beta_ci == (lo, hi)


def test_profile_interval_inside_the_bounds_uses_chi2():
    truth = toy_predictions("truth", seed=1)
    obs = binomial_data(truth.p_one(TRUE_BETA)[0], n=200, seed=2)
    spec = make_spec(truth, obs)
    f = fit(spec)
    lo, hi = f.intervals["beta"]
    assert lo < f.beta < hi
    pl = profile(spec, f, "beta", points=np.array([lo, hi]))
    assert np.allclose(2 * (f.loglik - pl.loglik), CRITICAL, atol=1e-3)
    # close to the Wald interval when the likelihood is nearly quadratic
    assert lo == pytest.approx(f.beta - 1.96 * f.se["beta"], abs=0.01)


#: The old implementation's numbers (commit 712fed2) on the toy fits, as float.hex: log-likelihood,
#: parameters, SEs, sum of the CV predictions, sum of the bootstrap betas and rs (50 samples).
OLD = {
    "binomial": [
        "-0x1.63a2cf44989c8p+6",
        "0x1.88cc79f1dec28p-1",
        "0x1.45f7478519aa8p-6",
        "0x1.be7727e85d52dp+3",
        "0x1.3380dbc8152aep+5",
        "0x1.8e0a3d48c430dp+5",
    ],
    "rating": [
        "0x1.5ec81aa013ceap+5",
        "0x1.7a2d426d76921p-1",
        "0x1.eff05ebc2b96cp+1",
        "0x1.4d18e35af1a32p-5",
        "0x1.06263cc632b89p-2",
        "0x1.bf4f37c5db885p+3",
        "0x1.274fa13ca5065p+5",
        "0x1.876a62a176550p+5",
    ],
    # issue 16: the lapse grid now reaches 0.9 (steps of 0.1), so the start, the CV folds and the
    # bootstrap moved (the fit's log-likelihood by 7e-10, beta by 1e-6)
    "lapse": [
        "-0x1.bb2457a7a1d22p+6",
        "0x1.a61112eda4713p-1",
        "0x1.b9f0d0efbdc7bp-3",
        "0x1.00006593fefb3p-5",
        "0x1.f6cef12be3923p-7",
        "0x1.c393eb20d8ebbp+3",
        "0x1.4522cbdd5e8e7p+5",
        "0x1.8dffb79a423fep+5",
    ],
}


@pytest.mark.parametrize("case", list(OLD))
def test_beta_and_lapse_fits_match_the_old_implementation(case):
    """Bit-identical on the CPU the numbers were recorded on. On another (an AMD EPYC, OpenBLAS's
    Haswell kernel, 2026-12-18) the optimum's last digits moved by up to 6e-9 of a value (an
    SE; beta by 1e-11), so within 1e-7: a change to the fitting still fails (issue 16's lapse
    grid moved beta by 1e-6)."""
    truth = toy_predictions("truth", seed=1)
    obs, lapse = {
        "binomial": (binomial_data(truth.p_one(TRUE_BETA)[0], n=200, seed=2), False),
        "rating": (rating_data(truth.p_one(TRUE_BETA)[0], precision=60.0, seed=3), False),
        "lapse": (binomial_data(truth.with_lapse(0.2).p_one(TRUE_BETA)[0], n=400, seed=4), True),
    }[case]
    spec = make_spec(truth, obs, fit_lapse=lapse)
    assert spec.beta_path and spec.free == ("choice.beta",) + (("choice.lapse",) if lapse else ())
    f = fit(spec, intervals=False)
    cv = cross_validate(spec)
    b = refit(spec, draw({obs.experiment: obs}, 50, seed=1))
    got = [float(f.loglik).hex(), *[float(v).hex() for v in f.params.values()]]
    got += [float(v).hex() for v in f.se.values()]
    got += [float(cv.predicted.sum()).hex(), float(b.beta.sum()).hex(), float(np.nansum(b.r)).hex()]
    assert [float.fromhex(x) for x in got] == pytest.approx(
        [float.fromhex(x) for x in OLD[case]], rel=1e-7
    )


def test_analysis_summary_and_fits_table_state_how_fits_were_made():
    n = 12
    p = toy_predictions("a", seed=1, n_problems=n).p_one(TRUE_BETA)[0]
    lab = binomial_data(p, n=10, seed=1)
    data = pd.DataFrame(
        [(pr, "lab", "binomial", lab.value[j], 10) for j, pr in enumerate(lab.problems)],
        columns=["problem", "experiment", "kind", "value", "n"],
    )
    preds = {"a": toy_predictions("a", seed=1, n_problems=n)}
    result = analyse(preds, data, n_samples=50, lapse=False)
    row = result.fits_table().iloc[0]
    assert row["free"] == "beta" and row["bounds"] == "beta [0, 50]"
    lapsed = analyse(preds, data, n_samples=50).fits_table().iloc[0]  # the default: a lapse
    assert lapsed["free"] == "beta lapse" and lapsed["bounds"] == "beta [0, 50]; lapse [0, 0.99]"
    assert lapsed["loglik"] >= lapsed["loglik_no_lapse"] - 1e-9
    assert row["beta_ci_low"] < row["beta"] < row["beta_ci_high"]
    assert row["optimizer"].startswith("statsmodels GenericLikelihoodModel")
    text = result.summary()
    assert "a" in text and "beta" in text and "[" in text
