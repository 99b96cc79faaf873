"""The paper's protocol, the bootstrap test of a difference in r, and the noise ceilings."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cogmodel.fitting import BootstrapFit, Observations, compare, draw, pearson_r
from cogmodel.fitting.ceiling import noise_ceiling
from cogmodel.fitting.protocol import (
    difference_test,
    paper_p_one,
    paper_protocol,
    resampled_r,
)
from cogmodel.variants import SolutionCosts, SumRule, VariantPredictions


def test_the_paper_formula_on_a_hand_computed_problem():
    # one-hand solutions cost 2 and 3, the two-hand one 2: the paper's e^-s ratio, whatever the
    # rule's own beta and lapse (the protocol fixes beta = 1 and drops the lapse)
    sol = SolutionCosts(1, (True, True, False), (2.0, 3.0, 2.0))
    preds = VariantPredictions("full-efficient", (1,), (sol,), SumRule(lapse=0.3, beta=4.0))
    by_hand = (math.exp(-2) + math.exp(-3)) / (math.exp(-2) + math.exp(-3) + math.exp(-2))
    assert paper_p_one(preds)[0] == pytest.approx(by_hand, rel=1e-12)


def _variant(name: str, costs: list[tuple[tuple[bool, ...], tuple[float, ...]]]):
    sols = tuple(SolutionCosts(i + 1, one, c) for i, (one, c) in enumerate(costs))
    return VariantPredictions(name, tuple(range(1, len(costs) + 1)), sols, SumRule())


def test_paper_protocol_scores_and_tests_the_paper_variants():
    rng = np.random.default_rng(0)
    n = 14
    costs = [((True, False), (float(a), float(b))) for a, b in rng.integers(1, 6, (n, 2))]
    noisy = [((True, False), (c[0] + rng.normal(0, 2), c[1])) for _, c in costs]
    preds = {"full-efficient": _variant("full-efficient", costs), "full": _variant("full", noisy)}
    p = paper_p_one(preds["full-efficient"])
    rows = [(i + 1, "mental", "rating", float(np.clip(p[i], 0, 1)), 40) for i in range(n)]
    rows += [(i + 1, "physical", "binomial", rng.binomial(10, p[i]) / 10, 10) for i in range(n)]
    data = pd.DataFrame(rows, columns=["problem", "experiment", "kind", "value", "n"])
    pp = paper_protocol(preds, data, n_samples=500, seed=3)
    mental = pp.row("full-efficient", "mental")
    assert mental.r == pytest.approx(1.0) and mental.paper_r == 0.74
    assert pp.row("full", "physical").r == pytest.approx(
        float(pearson_r(paper_p_one(preds["full"]), data[data.experiment == "physical"].value))
    )
    claims = [(t.claim.experiment, t.claim.variant_b) for t in pp.tests]
    assert claims == [("mental", "full"), ("physical", "full")]  # the claims whose variants ran
    assert pp.tests[0].test.p_one_sided < 0.05  # the exact model beats the noisy one on its data
    assert set(pp.table()["noise_ceiling"]) == {c.r for c in pp.ceilings.values()}


def _replicate(seed: int, noise_b: float, n: int = 34, samples: int = 1000):
    """Data y and two predictors a (noise 0.3) and b (noise_b) of its true values; the test."""
    rng = np.random.default_rng(seed)
    truth = rng.normal(0, 1, n)
    y = truth + rng.normal(0, 0.5, n)
    a = truth + rng.normal(0, 0.3, n)
    b = truth + rng.normal(0, noise_b, n)
    obs = Observations("x", "rating", tuple(range(n)), y, np.full(n, 40.0))
    s = draw({"x": obs}, n_samples=samples, seed=seed + 1)
    idx = np.arange(n)
    r_a, r_b = resampled_r(a, idx, s, obs), resampled_r(b, idx, s, obs)
    return difference_test(r_a, r_b, float(pearson_r(a, y)), float(pearson_r(b, y)))


def test_the_difference_test_detects_a_real_difference():
    tests = [_replicate(seed, noise_b=1.5) for seed in range(10)]
    assert sum(t.p_one_sided < 0.05 for t in tests) >= 8
    assert sum(t.p_two_sided < 0.05 for t in tests) >= 7
    assert all(t.r_diff > 0 for t in tests)


def test_the_difference_test_has_about_the_nominal_size():
    # a and b equally good (same noise): a two-sided 5% test should reject about 5% of the time
    p = np.array([_replicate(seed, noise_b=0.3, samples=500).p_two_sided for seed in range(200)])
    assert 0.01 <= np.mean(p < 0.05) <= 0.10
    # and the one-sided p is about uniform: a fifth of them below .2, with a tolerance
    one = np.array([_replicate(seed, noise_b=0.3, samples=500).p_one_sided for seed in range(80)])
    assert 0.08 <= np.mean(one < 0.2) <= 0.35


def test_identical_variants_are_not_tested():
    r = np.random.default_rng(0).uniform(0.3, 0.9, 200)
    a, b = BootstrapFit("a", "x", r, r), BootstrapFit("b", "x", r.copy(), r)
    c = compare(a, b, 0.5, 0.5)
    assert c.identical and math.isnan(c.p_two_sided) and math.isnan(c.p_one_sided)
    assert not compare(a, BootstrapFit("b", "x", r - 0.01, r), 0.5, 0.49).identical


def _true_binomial_ceiling(q: np.ndarray, n: int, rng: np.random.Generator) -> float:
    draws = rng.binomial(n, q, (4000, q.size)) / n
    return float(np.nanmean(pearson_r(q[None, :], draws)))


def test_the_binomial_ceiling_recovers_a_known_ceiling():
    rng = np.random.default_rng(5)
    q = rng.beta(1.5, 1.5, 34)  # true shares of one-hand use
    truth = _true_binomial_ceiling(q, 10, rng)
    estimates = []
    for _ in range(200):
        k = rng.binomial(10, q) / 10
        obs = Observations("physical", "binomial", tuple(range(34)), k, np.full(34, 10.0))
        c = noise_ceiling(obs)
        assert c.method == "binomial" and not c.lower_bound
        estimates.append(c.r)
    assert np.mean(estimates) == pytest.approx(truth, abs=0.02)
    assert np.quantile(np.abs(np.array(estimates) - truth), 0.9) < 0.1


def test_split_half_and_the_rating_bound():
    rng = np.random.default_rng(6)
    q = rng.beta(1.5, 1.5, 34)
    truth = _true_binomial_ceiling(q, 10, rng)
    splits = []
    for seed in range(30):
        responses = (rng.random((10, 34)) < q).astype(float)
        obs = Observations(
            "lab", "binomial", tuple(range(34)), responses.mean(0), np.full(34, 10.0), responses
        )
        c = noise_ceiling(obs, seed=seed)
        assert c.method == "split-half"
        splits.append(c.r)
    assert np.mean(splits) == pytest.approx(truth, abs=0.04)
    # ratings with a spread below the maximum: the bound is a lower bound of the true ceiling
    ratings = np.clip(q[None, :] + rng.normal(0, 0.1, (40, 34)), 0, 1)
    true_rel = np.var(q, ddof=1) / (np.var(q, ddof=1) + np.mean(ratings.var(0, ddof=1) / 40))
    obs = Observations("online", "rating", tuple(range(34)), ratings.mean(0), np.full(34, 40.0))
    bound = noise_ceiling(obs)
    assert bound.lower_bound and bound.r <= math.sqrt(true_rel) + 1e-9


def test_the_noise_ceiling_script_prints_both_paper_experiments():
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, str(root / "analyses" / "noise_ceiling.py")],
        capture_output=True,
        text=True,
        check=True,
        cwd=root,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
    ).stdout
    assert "physical" in out and "binomial" in out
    assert "mental" in out and "ceiling r >= " in out  # the ratings' ceiling is a lower bound
