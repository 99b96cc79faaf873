"""The all-problems path of the choice rules equals scoring each problem on its own."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.special import expit

from cogmodel.model.choice import BAND_MIN_WIDTH, ClassCosts, padded_logsumexp
from cogmodel.variants import ClassRule, MeanRule, SolutionCosts, SumRule, VariantPredictions

#: beta 0 (where 0 * inf would be nan), the fitting grid's range, and huge betas.
BETAS = np.concatenate([[0.0], np.geomspace(0.01, 100.0, 17), [1e3, 1e6]])


def random_solutions(seed: int, n_problems: int = 40) -> tuple[SolutionCosts, ...]:
    """Problems of very different sizes (one of 200 solutions) with empty classes and ties."""
    rng = np.random.default_rng(seed)
    sizes = [*rng.integers(0, 12, n_problems - 4), 0, 1, 40, 200]
    out = []
    for j, n in enumerate(sizes):
        one = rng.random(n) < rng.choice([0.0, 0.3, 1.0], p=[0.1, 0.8, 0.1])
        cost = np.round(rng.random(n) * 20.0, 1)  # rounded: ties between solutions
        out.append(SolutionCosts(j, tuple(map(bool, one)), tuple(map(float, cost))))
    return tuple(out)


def per_problem(vp: VariantPredictions, betas: np.ndarray) -> np.ndarray:
    return np.stack([vp.rule.p_one(s, betas) for s in vp.solutions], axis=1)


@pytest.mark.parametrize("rule", [SumRule(), MeanRule(), SumRule(lapse=0.2), MeanRule(lapse=0.1)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_all_problems_at_once_equal_each_problem_alone(rule: ClassRule, seed: int) -> None:
    sols = random_solutions(seed)
    vp = VariantPredictions("v", tuple(s.problem for s in sols), sols, rule)
    assert {s.n_one_hand == 0 for s in sols} == {True, False}  # empty classes are covered
    for betas in (BETAS, BETAS[:1], BETAS[5:6], np.array([-2.0, 3.0])):
        fast = vp.p_one(betas)
        assert fast.shape == (betas.size, len(sols))
        assert np.all(np.isfinite(fast))
        np.testing.assert_allclose(fast, per_problem(vp, betas), rtol=0, atol=1e-12)


@pytest.mark.parametrize("rule", [SumRule, MeanRule])
def test_the_rules_score_all_problems_at_once(rule: type[ClassRule]) -> None:
    # the per-problem fallback gives the same numbers, only many times slower: a fit calls
    # p_one thousands of times (a method once fell out of SumRule's body unnoticed)
    assert rule.p_classes_padded is not ClassRule.p_classes_padded


def test_bands_keep_padding_small_and_cover_every_problem_once() -> None:
    sols = random_solutions(3)
    costs = ClassCosts.of(sols)
    edge = np.isfinite(costs.edge)
    for layout in (costs.whole, costs.bands):
        cols = np.concatenate([c for c, _ in layout])
        assert sorted(cols) == sorted(np.flatnonzero(~edge))
    assert len(costs.whole) == 1 and len(costs.bands) > 1
    for cols, padded in costs.bands:
        real = padded.one_mask.sum() + padded.two_mask.sum()
        assert padded.one.size + padded.two.size <= 4 * max(real, BAND_MIN_WIDTH * len(cols))
        assert np.all(np.isinf(padded.one[~padded.one_mask]))
    # a single beta takes one padding (few calls), a grid of betas the bands (few entries)
    assert costs.layout(1) is costs.whole and costs.layout(121) is costs.bands


def test_padded_logsumexp_is_scipys_on_each_row() -> None:
    from scipy.special import logsumexp

    rng = np.random.default_rng(4)
    x = rng.normal(size=(3, 6, 9)) * 50.0
    x[:, 0, :4] = 7.0  # ties at the maximum
    mask = rng.random((6, 9)) < 0.6
    mask[1] = False  # an empty row
    mask[0, :4] = True
    got = padded_logsumexp(x, mask)
    for i in range(6):
        want = logsumexp(x[:, i, mask[i]], axis=-1) if mask[i].any() else -np.inf
        np.testing.assert_allclose(got[:, i], want, rtol=1e-15, atol=0)


@dataclass(frozen=True)
class CheapestRule(ClassRule):
    """A user's rule that writes only p_classes (as in analyses/example_variants.py)."""

    def p_classes(self, one: np.ndarray, two: np.ndarray, betas: np.ndarray) -> np.ndarray:
        return expit(betas * (two.min() - one.min()))


def test_a_rule_without_the_vectorised_hook_gives_the_same_numbers() -> None:
    sols = random_solutions(5)
    vp = VariantPredictions("v", tuple(s.problem for s in sols), sols, CheapestRule(lapse=0.05))
    assert np.array_equal(vp.p_one(BETAS), per_problem(vp, BETAS))


def test_with_lapse_and_with_values_share_the_padding() -> None:
    sols = random_solutions(6)
    vp = VariantPredictions("v", tuple(s.problem for s in sols), sols, SumRule())
    vp.p_one(1.0)
    lapsed = vp.with_lapse(0.3)
    assert lapsed.classes is vp.classes
    assert vp.with_values({"beta": 2.0}).classes is vp.classes
    np.testing.assert_allclose(lapsed.p_one(BETAS), 0.7 * vp.p_one(BETAS) + 0.15, atol=1e-15)
