"""Choice rules: the paper's sum rule, the class-mean rule, edge cases, lapse, stability."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cogmodel.errors import CogmodelError
from cogmodel.variants import (
    P_UNSOLVED,
    ChoiceRule,
    MeanRule,
    SolutionCosts,
    SumRule,
    VariantPredictions,
    degenerate,
    mix_lapse,
    normalise_betas,
    parameters_of,
)

BETAS = np.array([0.0, 0.5, 1.0, 3.0])


def sol(problem: int, *pairs: tuple[bool, float]) -> SolutionCosts:
    return SolutionCosts(problem, tuple(one for one, _ in pairs), tuple(float(c) for _, c in pairs))


def test_sum_rule_matches_paper_formula() -> None:
    s = sol(1, (True, 4), (True, 5), (False, 3), (False, 6))
    for beta in BETAS:
        w = np.exp(-beta * np.array([4, 5, 3, 6]))
        expected = (w[0] + w[1]) / w.sum()
        assert SumRule().p_one(s, beta)[0] == pytest.approx(expected, rel=1e-12)


def test_mean_rule_uses_class_means_not_counts() -> None:
    # Many cheap-ish two-hand solutions: the sum rule counts them, the mean rule does not.
    s = sol(1, (True, 4), (False, 4), (False, 4), (False, 4))
    assert MeanRule().p_one(s, 2.0)[0] == pytest.approx(0.5)
    assert SumRule().p_one(s, 2.0)[0] == pytest.approx(0.25)
    s2 = sol(2, (True, 3), (True, 5), (False, 5))
    expected = np.exp(-1.5 * 4) / (np.exp(-1.5 * 4) + np.exp(-1.5 * 5))
    assert MeanRule().p_one(s2, 1.5)[0] == pytest.approx(expected)


@pytest.mark.parametrize("rule", [SumRule(), MeanRule()])
def test_empty_classes(rule: ChoiceRule) -> None:
    assert np.all(rule.p_one(sol(1, (False, 3), (False, 4)), BETAS) == 0.0)
    assert np.all(rule.p_one(sol(1, (True, 3)), BETAS) == 1.0)
    assert np.all(rule.p_one(SolutionCosts(1, (), ()), BETAS) == P_UNSOLVED)


@pytest.mark.parametrize("cls", [SumRule, MeanRule])
def test_lapse_mixes_in_a_coin_flip(cls: type) -> None:
    rule = cls(lapse=0.1)
    assert np.allclose(rule.p_one(sol(1, (False, 3)), BETAS), 0.05)
    assert np.allclose(rule.p_one(sol(1, (True, 3)), BETAS), 0.95)
    s = sol(1, (True, 4), (False, 3))
    assert np.allclose(rule.p_one(s, BETAS), 0.9 * cls().p_one(s, BETAS) + 0.05)
    with pytest.raises(ValueError):
        cls(lapse=1.5)


@pytest.mark.parametrize("rule", [SumRule(), MeanRule()])
def test_stable_for_huge_beta_and_cost(rule: ChoiceRule) -> None:
    s = sol(1, (True, 1000.0), (False, 1001.0))
    p = rule.p_one(s, np.array([1e3, 1e6, -1e6]))
    assert np.all(np.isfinite(p))
    assert p[0] == pytest.approx(1.0) and p[1] == pytest.approx(1.0) and p[2] == pytest.approx(0)
    # beta = 0: indifferent between solutions (sum rule) or classes (mean rule)
    assert rule.p_one(s, 0.0)[0] == pytest.approx(0.5)


@given(
    st.lists(st.tuples(st.booleans(), st.floats(0, 50)), min_size=1, max_size=8),
    st.floats(0, 20),
)
def test_sum_rule_is_a_probability_and_monotone_in_one_hand_cost(
    pairs: list[tuple[bool, float]], beta: float
) -> None:
    s = sol(1, *pairs)
    p = SumRule().p_one(s, beta)[0]
    assert 0.0 <= p <= 1.0
    # making every one-hand solution dearer never raises P(one)
    dearer = sol(1, *[(one, c + (1.0 if one else 0.0)) for one, c in pairs])
    assert SumRule().p_one(dearer, beta)[0] <= p + 1e-12


def test_variant_predictions_shape_and_lapse() -> None:
    sols = (
        sol(1, (True, 3), (False, 2)),
        sol(2, (False, 4)),
        SolutionCosts(3, (), ()),
    )
    vp = VariantPredictions("v", (1, 2, 3), sols, SumRule())
    p = vp.p_one(BETAS)
    assert p.shape == (4, 3)
    assert np.allclose(p[:, 1], 0.0) and np.allclose(p[:, 2], 0.5)
    assert p[0, 0] == pytest.approx(0.5) and p[3, 0] == pytest.approx(1 / (1 + np.exp(3)))
    assert vp.p_one(1.0).shape == (1, 3)
    lapsed = vp.with_lapse(0.2)
    assert lapsed.rule == SumRule(0.2) and vp.rule == SumRule()
    assert np.allclose(lapsed.p_one(BETAS)[:, 1], 0.1)
    assert vp.unsolved == (3,)
    assert list(vp.n_one_hand()) == [1, 0, 0] and list(vp.n_two_hand()) == [1, 1, 0]


def test_invalid_inputs_are_rejected() -> None:
    with pytest.raises(ValueError):
        SolutionCosts(1, (True,), (1.0, 2.0))
    with pytest.raises(ValueError):
        SolutionCosts(1, (True,), (float("nan"),))
    with pytest.raises(ValueError):
        VariantPredictions("v", (1, 2), (sol(1, (True, 1)),), SumRule())


def test_rules_declare_beta_and_lapse_and_default_to_the_papers_beta() -> None:
    s = sol(1, (True, 4), (False, 3))
    for rule in (SumRule(), MeanRule()):
        assert [p.name for p in parameters_of(rule)] == ["beta", "lapse"]
        assert rule.beta == 1.0 and np.array_equal(rule.p_one(s), rule.p_one(s, 1.0))
    assert SumRule(beta=2.0).p_one(s)[0] == pytest.approx(SumRule().p_one(s, 2.0)[0])
    with pytest.raises(ValueError):
        SumRule(beta=-1.0)


def test_public_building_blocks() -> None:
    assert degenerate(sol(1, (True, 4), (False, 3)), 2) is None
    assert np.array_equal(degenerate(sol(1, (False, 3)), 2), [0.0, 0.0])
    assert np.array_equal(degenerate(SolutionCosts(1, (), ()), 1), [P_UNSOLVED])
    p = np.array([0.0, 1.0])
    assert mix_lapse(p, 0.0) is p and np.allclose(mix_lapse(p, 0.2), [0.1, 0.9])
    assert normalise_betas(2.0).shape == (1,)


def test_variant_predictions_with_values() -> None:
    sols = (sol(1, (True, 3), (False, 2)), sol(2, (True, 1), (False, 4)))
    vp = VariantPredictions("v", (1, 2), sols, SumRule())
    hot = vp.with_values({"beta": 2.0, "choice.lapse": 0.1})
    assert hot.rule == SumRule(lapse=0.1, beta=2.0)
    assert np.allclose(hot.p_one(), vp.with_lapse(0.1).p_one(2.0))
    assert vp.values() == {"choice.beta": 1.0, "choice.lapse": 0.0}
    with pytest.raises(CogmodelError, match=r"choice\.beta, choice\.lapse"):
        vp.with_values({"temperature": 1.0})
    with pytest.raises(CogmodelError, match="outside its bounds"):
        vp.with_values({"lapse": 2.0})
    with pytest.raises(CogmodelError, match="unknown"):  # no model: no cost parameters
        vp.with_values({"cost.fall": 1.0})
