"""Fitting: likelihoods, ML fits, parameter recovery, cross-validation, bootstrap, comparisons."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from cogmodel.cache import Cache
from cogmodel.errors import DataFileError
from cogmodel.fitting import (
    BetaMean,
    Binomial,
    Gaussian,
    Observations,
    analyse,
    compare,
    cross_validate,
    draw,
    experiments,
    fit,
    make_spec,
    pearson_r,
    refit,
)
from cogmodel.fitting.bootstrap import best_on_grid
from cogmodel.fitting.likelihood import clip, loglik_obs, squeeze
from cogmodel.model.choice import SolutionCosts, SumRule, VariantPredictions

N_PROBLEMS = 30


def toy_predictions(name: str, seed: int, n_problems: int = N_PROBLEMS) -> VariantPredictions:
    """Hand-made solution sets: 2-7 solutions per problem, both hands represented, costs 2-9."""
    rng = np.random.default_rng(seed)
    sols = []
    for i in range(1, n_problems + 1):
        k = int(rng.integers(2, 8))
        one = [True, False] + [bool(x) for x in rng.integers(0, 2, k - 2)]
        cost = rng.integers(2, 9, k) + 0.5 * rng.integers(0, 2, k)
        sols.append(SolutionCosts(i, tuple(one), tuple(float(c) for c in cost)))
    return VariantPredictions(name, tuple(range(1, n_problems + 1)), tuple(sols), SumRule())


def binomial_data(p: np.ndarray, n: int, seed: int, name: str = "lab") -> Observations:
    k = np.random.default_rng(seed).binomial(n, p)
    problems = tuple(range(1, p.size + 1))
    return Observations(name, "binomial", problems, k / n, np.full(p.size, float(n)))


def rating_data(p: np.ndarray, precision: float, seed: int, name: str = "online") -> Observations:
    pc = np.clip(p, 0.02, 0.98)
    y = np.random.default_rng(seed).beta(pc * precision, (1 - pc) * precision)
    problems = tuple(range(1, p.size + 1))
    return Observations(name, "rating", problems, y, np.full(p.size, 40.0))


TRUE_BETA = 0.8


@pytest.fixture(scope="module")
def truth() -> VariantPredictions:
    return toy_predictions("truth", seed=1)


def test_likelihoods_match_scipy_distributions():
    value = np.array([0.3, 0.0, 1.0, 0.55])
    n = np.array([10.0, 10.0, 10.0, 40.0])
    p = np.array([0.4, 0.2, 0.9, 0.5])
    k = value * n
    assert np.allclose(loglik_obs(Binomial(), value, n, p), stats.binom.logpmf(k, n, p))
    phi = 25.0
    y = squeeze(value, n)
    expected = stats.beta.logpdf(y, p * phi, (1 - p) * phi)
    assert np.allclose(loglik_obs(BetaMean(), value, n, p, np.log(phi)), expected)
    sigma = 0.2
    expected = stats.norm.logpdf(value, p, sigma)
    assert np.allclose(loglik_obs(Gaussian(), value, n, p, np.log(sigma)), expected)


def test_fractional_counts_are_not_rounded():
    # 0.708 of 10 is 7.08 people: between the integer likelihoods, not equal to either.
    ll = loglik_obs(Binomial(), np.array([0.708]), np.array([10.0]), np.array([0.5]))[0]
    near = [stats.binom.logpmf(k, 10, 0.5) for k in (7, 8)]
    assert min(near) < ll < max(near)


def test_binomial_parameter_recovery(truth):
    """Simulate 200 people per problem at beta = 0.8; recover it within 10% and 3 SE."""
    obs = binomial_data(truth.p_one(TRUE_BETA)[0], n=200, seed=2)
    f = fit(make_spec(truth, obs))
    assert f.converged
    assert abs(f.beta - TRUE_BETA) < 0.10 * TRUE_BETA
    assert abs(f.beta - TRUE_BETA) < 3 * f.se["beta"]
    # statsmodels' results object agrees with the reported numbers
    assert f.results.llf == pytest.approx(f.loglik)
    assert f.results.aic == pytest.approx(f.aic)
    assert f.results.bic == pytest.approx(f.bic)
    assert f.r > 0.9


def test_beta_likelihood_parameter_recovery(truth):
    """Means of ratings with precision 60: beta within 20%, precision within a factor of 2."""
    obs = rating_data(truth.p_one(TRUE_BETA)[0], precision=60.0, seed=3)
    f = fit(make_spec(truth, obs))
    assert abs(f.beta - TRUE_BETA) < 0.20 * TRUE_BETA
    assert abs(f.params["log_precision"] - np.log(60.0)) < np.log(2.0)
    assert f.aic == pytest.approx(-2 * f.loglik + 2 * 2)


def test_lapse_recovery_when_asked(truth):
    lapsed = truth.with_lapse(0.2)
    obs = binomial_data(lapsed.p_one(TRUE_BETA)[0], n=400, seed=4)
    f = fit(make_spec(truth, obs, fit_lapse=True))
    assert abs(f.lapse - 0.2) < 0.08
    assert abs(f.beta - TRUE_BETA) < 0.25 * TRUE_BETA
    assert f.aic == pytest.approx(-2 * f.loglik + 2 * 2)


def test_least_squares_option_fits_the_mean(truth):
    obs = rating_data(truth.p_one(TRUE_BETA)[0], precision=200.0, seed=5)
    ml = fit(make_spec(truth, obs))
    lsq = fit(make_spec(truth, obs, method="lsq"))
    assert lsq.likelihood == "lsq"
    assert abs(lsq.beta - TRUE_BETA) < 0.25 * TRUE_BETA
    assert lsq.rmse <= ml.rmse + 1e-9  # least squares minimises exactly this


def test_cross_validation_never_sees_the_held_out_problem(truth):
    obs = binomial_data(truth.p_one(TRUE_BETA)[0], n=50, seed=6)
    spec = make_spec(truth, obs)
    cv = cross_validate(spec)
    changed = obs.value.copy()
    changed[4] = 1.0 - changed[4]
    obs2 = Observations(obs.experiment, obs.kind, obs.problems, changed, obs.n)
    cv2 = cross_validate(make_spec(truth, obs2))
    assert cv2.predicted[4] == pytest.approx(cv.predicted[4])
    others = np.arange(N_PROBLEMS) != 4
    assert not np.allclose(cv2.predicted[others], cv.predicted[others])
    assert np.all(np.abs(cv.betas - TRUE_BETA) < 0.5)
    assert cv.r <= fit(spec).r + 1e-9


def test_weighted_pearson_is_pearson_of_repeated_rows():
    rng = np.random.default_rng(0)
    x, y = rng.random(8), rng.random(8)
    w = np.array([0, 1, 2, 1, 3, 0, 1, 1])
    expected = np.corrcoef(np.repeat(x, w), np.repeat(y, w))[0, 1]
    assert pearson_r(x, y, w) == pytest.approx(expected)
    assert np.isnan(pearson_r(np.ones(5), rng.random(5)))


def test_bootstrap_refit_equals_an_explicit_fit_on_the_resampled_data(truth):
    obs = binomial_data(truth.p_one(TRUE_BETA)[0], n=30, seed=7)
    spec = make_spec(truth, obs)
    samples = draw({obs.experiment: obs}, n_samples=5, seed=11)
    boot = refit(spec, samples)
    for s in range(5):
        w = samples.weights[s]
        ll = spec.grid_loglik_obs() @ w
        best = spec.grid_params[np.argmax(ll)]
        assert boot.beta[s] == pytest.approx(best[0])
        p = spec.predict(best)
        rep = w.astype(int)
        assert boot.r[s] == pytest.approx(
            np.corrcoef(np.repeat(p, rep), np.repeat(obs.value, rep))[0, 1]
        )


def test_branch_and_bound_finds_the_first_maximum_of_the_whole_product():
    rng = np.random.default_rng(3)
    shape = (3, 40, 5)
    # smooth in beta like a log-likelihood, with exact ties (repeated beta columns)
    betas = np.repeat(np.linspace(0.0, 2.0, 20), 2)
    centre = rng.normal(1.0, 0.5, (12, shape[0], 1, shape[2]))
    cube = -((betas[None, None, :, None] - centre) ** 2) * rng.random((12, 1, 1, 1))
    cube[:, 2] = cube[:, 0]  # ties across blocks too
    per_problem = cube.reshape(12, -1)
    w = rng.multinomial(12, np.ones(12) / 12, size=300).astype(float)
    w[:5] = 0.0
    w[:5, 0] = 12.0  # one problem only: many ties
    assert np.array_equal(best_on_grid(w, per_problem, shape), np.argmax(w @ per_problem, axis=1))


def test_bootstrap_is_seeded(truth):
    obs = rating_data(truth.p_one(TRUE_BETA)[0], precision=40.0, seed=8)
    spec = make_spec(truth, obs)
    a = refit(spec, draw({"online": obs}, 300, seed=5))
    b = refit(spec, draw({"online": obs}, 300, seed=5))
    c = refit(spec, draw({"online": obs}, 300, seed=6))
    assert np.array_equal(a.r, b.r) and np.array_equal(a.beta, b.beta)
    assert not np.array_equal(a.r, c.r)
    lo, hi = a.ci()
    assert lo < fit(spec).r < hi


def test_paired_comparison_prefers_the_true_model(truth):
    obs = binomial_data(truth.p_one(TRUE_BETA)[0], n=20, seed=9)
    wrong = toy_predictions("wrong", seed=99)
    samples = draw({"lab": obs}, 400, seed=1)
    good, bad = make_spec(truth, obs), make_spec(wrong, obs)
    bg, bb = refit(good, samples), refit(bad, samples)
    c = compare(bg, bb, fit(good).r, fit(bad).r)
    assert c.r_diff > 0 and c.ci_low > 0 and c.p_one_sided < 0.05 and c.p_two_sided < 0.05
    reverse = compare(bb, bg, fit(bad).r, fit(good).r)
    assert reverse.p_one_sided > 0.95 and reverse.p_two_sided == pytest.approx(c.p_two_sided)
    assert reverse.r_diff == pytest.approx(-c.r_diff)


def _participant_frame(responses: np.ndarray, experiment: str, kind: str) -> pd.DataFrame:
    people, problems = np.meshgrid(
        np.arange(responses.shape[0]), np.arange(1, responses.shape[1] + 1), indexing="ij"
    )
    rows = pd.DataFrame(
        {
            "participant": people.ravel().astype(str),
            "problem": problems.ravel(),
            "experiment": experiment,
            "kind": kind,
            "response": responses.ravel(),
        }
    )
    grouped = rows.groupby(["experiment", "problem"], sort=False)
    data = grouped.agg(
        kind=("kind", "first"), value=("response", "mean"), n=("response", "size")
    ).reset_index()
    data.attrs["participants"] = rows
    return data


def test_participants_are_resampled_when_the_data_has_them(truth):
    p = truth.p_one(TRUE_BETA)[0]
    rng = np.random.default_rng(3)
    responses = (rng.random((12, N_PROBLEMS)) < p).astype(float)
    data = _participant_frame(responses, "lab", "binomial")
    exps = experiments(data)
    assert exps["lab"].responses.shape == (12, N_PROBLEMS)
    with_people = draw(exps, 200, seed=2)
    without = draw(exps, 200, seed=2, participants=False)
    assert "lab" in with_people.values and "lab" not in without.values
    assert np.array_equal(with_people.weights, without.weights)  # same problem draws
    values = with_people.values["lab"]
    assert np.all(with_people.counts["lab"] == 12)
    assert not np.allclose(values, exps["lab"].value)
    # every resampled value is a mean of 12 of the 0/1 responses
    assert np.allclose(values * 12, np.round(values * 12))
    spec = make_spec(truth, exps["lab"])
    wide = refit(spec, with_people)
    narrow = refit(spec, without)
    assert np.nanstd(wide.r) > np.nanstd(narrow.r)


def test_identical_participants_leave_the_problem_bootstrap_unchanged(truth):
    p = truth.p_one(TRUE_BETA)[0]
    responses = np.tile(np.round(p, 2), (6, 1))
    exps = experiments(_participant_frame(responses, "online", "rating"))
    spec = make_spec(truth, exps["online"])
    a = refit(spec, draw(exps, 100, seed=4))
    b = refit(spec, draw(exps, 100, seed=4, participants=False))
    assert np.allclose(a.r, b.r, equal_nan=True)


def test_analyse_tables_and_data_checks():
    n = 15
    p = toy_predictions("full-efficient", seed=1, n_problems=n).p_one(TRUE_BETA)[0]
    lab = binomial_data(p, n=10, seed=1)
    online = rating_data(p, precision=40.0, seed=2)
    rows = []
    for obs in (lab, online):
        for j, problem in enumerate(obs.problems):
            rows.append((problem, obs.experiment, obs.kind, obs.value[j], int(obs.n[j])))
    data = pd.DataFrame(rows, columns=["problem", "experiment", "kind", "value", "n"])
    preds = {
        "full-efficient": toy_predictions("full-efficient", seed=1, n_problems=n),
        "symbolic": toy_predictions("symbolic", seed=7, n_problems=n),
    }
    result = analyse(preds, data, n_samples=200, seed=3)
    table = result.fits_table()
    assert list(table["variant"]) == ["full-efficient"] * 2 + ["symbolic"] * 2
    assert table.loc[0, "r_ci_low"] < table.loc[0, "r"] < table.loc[0, "r_ci_high"]
    comps = result.comparisons_table()
    assert list(comps["experiment"]) == ["lab", "online"]
    assert (comps["variant_a"] == "full-efficient").all()
    assert result.best("lab").variant == "full-efficient"
    assert len(result.human) == 1 and result.human[0].n_problems == n
    assert len(result.predictions_table()) == 4 * n
    bad = pd.concat([data, data.iloc[[0]].assign(problem=999)], ignore_index=True)
    with pytest.raises(DataFileError, match="999"):
        analyse(preds, bad, n_samples=10)


def lab_and_online_frame(n: int) -> pd.DataFrame:
    """A data frame of a binomial ("lab") and a rating ("online") experiment on ``n`` problems."""
    p = toy_predictions("full-efficient", seed=1, n_problems=n).p_one(TRUE_BETA)[0]
    lab, online = binomial_data(p, n=10, seed=1), rating_data(p, precision=40.0, seed=2)
    rows = [
        (problem, obs.experiment, obs.kind, obs.value[j], int(obs.n[j]))
        for obs in (lab, online)
        for j, problem in enumerate(obs.problems)
    ]
    return pd.DataFrame(rows, columns=["problem", "experiment", "kind", "value", "n"])


def test_analyse_reads_each_variants_fits_from_the_cache_until_an_input_changes(tmp_path):
    n = 12
    data = lab_and_online_frame(n)
    preds = {name: toy_predictions(name, seed=s, n_problems=n) for name, s in (("a", 1), ("b", 7))}

    def tables(result) -> list[str]:
        frames = (result.fits_table(), result.comparisons_table(), result.predictions_table())
        return [f.to_csv() for f in frames] + [result.summary()]

    fresh = tables(analyse(preds, data, n_samples=100, seed=3))
    cache = Cache(tmp_path)
    assert tables(analyse(preds, data, n_samples=100, seed=3, cache=cache)) == fresh
    assert (cache.stats.hits, cache.stats.misses) == (0, 4)  # 2 variants x 2 experiments
    assert tables(analyse(preds, data, n_samples=100, seed=3, cache=cache)) == fresh
    assert (cache.stats.hits, cache.stats.misses) == (4, 4)
    analyse(preds, data, n_samples=100, seed=4, cache=cache)  # other resamples: every fit anew
    preds["b"] = toy_predictions("b", seed=8, n_problems=n)  # other predictions: b's fits anew
    analyse(preds, data, n_samples=100, seed=4, cache=cache)
    assert (cache.stats.hits, cache.stats.misses) == (6, 10)


def test_analyse_in_two_processes_gives_the_numbers_of_one(tmp_path):
    """The fits the cache lacks are computed in forked processes: the same numbers, in the same
    order, each stored, whatever the number of processes."""
    n = 12
    data = lab_and_online_frame(n)
    names = (("a", 1), ("b", 7), ("c", 9))
    preds = {name: toy_predictions(name, seed=s, n_problems=n) for name, s in names}

    def tables(result) -> list[str]:
        frames = (result.fits_table(), result.comparisons_table(), result.predictions_table())
        return [f.to_csv() for f in frames] + [result.summary()]

    one = tables(analyse(preds, data, n_samples=100, seed=3))
    assert tables(analyse(preds, data, n_samples=100, seed=3, n_jobs=2)) == one
    cache = Cache(tmp_path)
    analyse({"b": preds["b"]}, data, n_samples=100, seed=3, cache=cache)  # b's two fits stored
    assert tables(analyse(preds, data, n_samples=100, seed=3, cache=cache, n_jobs=2)) == one
    assert (cache.stats.hits, cache.stats.misses) == (2, 2 + 4)
    assert tables(analyse(preds, data, n_samples=100, seed=3, cache=cache, n_jobs=2)) == one
    assert (cache.stats.hits, cache.stats.misses) == (2 + 6, 6)  # the processes stored theirs


@pytest.mark.parametrize("method", ["ml", "lsq"])
@pytest.mark.parametrize("kind", ["binomial", "rating"])
def test_grid_coefficients_computed_per_distinct_prediction_are_the_full_grids(kind, method):
    """``FitSpec.grid_coefs`` evaluates the likelihood once per distinct prediction and spreads
    the values: bit for bit the coefficients of every grid point computed directly."""
    preds = toy_predictions("v", seed=4, n_problems=12)
    p = preds.p_one(TRUE_BETA)[0]
    obs = binomial_data(p, 10, seed=1) if kind == "binomial" else rating_data(p, 40.0, seed=2)
    for spec in (
        make_spec(preds, obs, method=method, fit_lapse=True),
        make_spec(preds.with_lapse(0.0), obs, method=method, fit_lapse=False),
    ):
        grid = clip(spec.grid_predictions)
        direct = spec.likelihood.coefs(
            grid[:, :, None, :], spec.likelihood.nuisance_grid()[None, None, :, None]
        )
        direct = direct.reshape(direct.shape[0], -1, direct.shape[-1])
        assert np.unique(grid).size < grid.size  # repeats, or this test shows nothing
        np.testing.assert_array_equal(spec.grid_coefs(), direct)


def test_an_se_wider_than_the_parameters_range_is_not_reported():
    """A flat likelihood's numerical Hessian has a sign of noise: on Exp 1 the two symbolic
    variants' beta (one fit, 17.25 in [0, 50], profile interval [0, 50]) read an SE of 35334.6
    in one and none in the other, and which one flipped across CPUs. Such an SE, like one at a
    bound, is reported as missing."""
    from cogmodel.fitting.fit import _locates

    assert _locates(17.25, (0.0, 50.0), 3.0)
    assert not _locates(17.25, (0.0, 50.0), 35334.6)
    assert not _locates(17.25, (0.0, 50.0), float("nan"))
    assert not _locates(50.0, (0.0, 50.0), 1.0)
