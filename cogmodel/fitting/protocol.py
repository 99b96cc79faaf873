"""The paper's own protocol (Yildirim et al. 2017, section "Simulations and results").

No temperature, no lapse, nothing fitted: for problem i,

    P(one hand) = sum_{j in one-hand solutions} e^{-s_ij} / sum_{j in all solutions} e^{-s_ij},

with s the symbolic complexity for the symbolic models and f (s plus the multi-block and fall
surcharges) for the full ones -- the sum rule at beta = 1 over the cost of each of the four
paper variants (:data:`~cogmodel.model.variants.PAPER_VARIANTS`). Each variant is scored by the
Pearson r of these predictions with each experiment's data, with a bootstrap CI, and the paper's
comparisons are direct bootstrap tests of the difference in r (:func:`difference_test`).

The resamples are those of :func:`~cogmodel.fitting.bootstrap.draw` with the same seed as the
rest of the analysis: problems with replacement, and participants within problems where the data
file has one row per participant (the paper's data are aggregates, so there only problems).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from cogmodel.fitting.bootstrap import (
    TEST_METHOD,
    DifferenceTest,
    Resamples,
    difference_test,
    draw,
    percentile_ci,
)
from cogmodel.fitting.ceiling import NoiseCeiling, noise_ceiling
from cogmodel.fitting.data import Observations, columns_for, experiments
from cogmodel.fitting.spec import Predictions
from cogmodel.fitting.stats import pearson_r
from cogmodel.model.variants import PAPER_VARIANTS

__all__ = [
    "PAPER_CLAIMS",
    "PAPER_R",
    "TEST_METHOD",
    "DifferenceTest",
    "PaperClaim",
    "PaperProtocol",
    "ProtocolR",
    "ProtocolTest",
    "difference_test",
    "paper_p_one",
    "paper_protocol",
]

#: Where the paper states its results (the LaTeX source in /work/shared/reference/).
PAPER_SOURCE = "Yildirim et al. (2017), Model > Simulations and results; Exp 2 > Results"
#: r the paper reports in its text, by (experiment, variant). Exp 1: "r = .68 of the full model
#: compared to r = 0.63 of a model that doesn't take into account efficiency" (full-efficient and
#: full, as the same paragraph's "efficient solutions versus all solutions, p = .06" reads).
PAPER_R: dict[tuple[str, str], float] = {
    ("mental", "full-efficient"): 0.74,
    ("physical", "full-efficient"): 0.68,
    ("physical", "full"): 0.63,
}
#: The paper's r between the two experiments' data (Exp 2 results).
PAPER_HUMAN_R = 0.73


@dataclass(frozen=True)
class PaperClaim:
    """A comparison the paper makes: variant a correlates better than b on an experiment."""

    experiment: str
    variant_a: str
    variant_b: str
    paper: str


#: The paper's comparisons, each in the direction its text argues (a better than b).
PAPER_CLAIMS: tuple[PaperClaim, ...] = (
    PaperClaim("mental", "full-efficient", "symbolic-efficient", "p < .05"),
    PaperClaim("mental", "full-efficient", "symbolic", "p < .05"),
    PaperClaim("mental", "full-efficient", "full", "p < .05"),
    PaperClaim("physical", "full-efficient", "full", "p = .06 (no difference)"),
)


def paper_p_one(predictions: Predictions) -> np.ndarray:
    """The paper's formula: the variant's choice rule at beta = 1 without a lapse, per problem."""
    return predictions.with_lapse(0.0).p_one(1.0)[0]


@dataclass(frozen=True, eq=False)
class ProtocolR:
    """One paper variant on one experiment: r of the paper's predictions, bootstrap CI."""

    variant: str
    experiment: str
    r: float
    ci_low: float
    ci_high: float
    paper_r: float
    n_undefined: int
    predicted: np.ndarray


@dataclass(frozen=True)
class ProtocolTest:
    """One of the paper's comparisons, tested (a better than b)."""

    claim: PaperClaim
    test: DifferenceTest


@dataclass(frozen=True, eq=False)
class PaperProtocol:
    """Results of :func:`paper_protocol`, in the order of PAPER_VARIANTS x experiments."""

    rows: tuple[ProtocolR, ...]
    tests: tuple[ProtocolTest, ...]
    ceilings: dict[str, NoiseCeiling]
    n_samples: int
    seed: int
    participants_resampled: tuple[str, ...]

    def row(self, variant: str, experiment: str) -> ProtocolR:
        return next(r for r in self.rows if (r.variant, r.experiment) == (variant, experiment))

    def table(self) -> pd.DataFrame:
        """paper_protocol.csv: one row per variant and experiment."""
        return pd.DataFrame(
            [
                {
                    "variant": r.variant,
                    "experiment": r.experiment,
                    "r": r.r,
                    "r_ci_low": r.ci_low,
                    "r_ci_high": r.ci_high,
                    "paper_r": r.paper_r,
                    "noise_ceiling": self.ceilings[r.experiment].r,
                    "undefined_resamples": r.n_undefined,
                }
                for r in self.rows
            ]
        )

    def tests_table(self) -> pd.DataFrame:
        """paper_tests.csv: one row per paper comparison that could be run."""
        claim_fields = ("experiment", "variant_a", "variant_b")
        test_fields = ("r_diff", "ci_low", "ci_high", "p_two_sided", "p_one_sided")
        test_fields += ("p_percentile_two_sided", "p_percentile_one_sided")
        return pd.DataFrame(
            [
                [getattr(t.claim, f) for f in claim_fields]
                + [getattr(t.test, f) for f in test_fields]
                + [t.claim.paper]
                for t in self.tests
            ],
            columns=[*claim_fields, *test_fields, "paper"],
        )


def resampled_r(
    p: np.ndarray, obs_index: np.ndarray, samples: Resamples, obs: Observations
) -> np.ndarray:
    """r of fixed predictions with every resample's data (weighted by problem multiplicity)."""
    w, values, _ = samples.data_for(obs)
    return pearson_r(p[obs_index][None, :], values, w)


def paper_protocol(
    predictions: Mapping[str, Predictions],
    data: pd.DataFrame,
    n_samples: int = 10_000,
    seed: int = 0,
    participants: bool = True,
    samples: Resamples | None = None,
) -> PaperProtocol:
    """The paper's protocol for the paper variants among ``predictions`` (module docstring).

    ``samples`` reuses an analysis's resamples (same seed, same draws); otherwise they are drawn
    here exactly as :func:`~cogmodel.fitting.analysis.analyse` draws them.
    """
    exps = experiments(data)
    if samples is None:
        samples = draw(exps, n_samples=n_samples, seed=seed, participants=participants)
    names = [v for v in PAPER_VARIANTS if v in predictions]
    rows: list[ProtocolR] = []
    boot: dict[tuple[str, str], np.ndarray] = {}
    for v in names:
        p = paper_p_one(predictions[v])
        for e, obs in exps.items():
            idx = columns_for(predictions[v].problems, obs.problems, f"the predictions of {v}")
            r_s = resampled_r(p, idx, samples, obs)
            boot[v, e] = r_s
            lo, hi = percentile_ci(r_s)
            rows.append(
                ProtocolR(
                    variant=v,
                    experiment=e,
                    r=float(pearson_r(p[idx], obs.value)),
                    ci_low=lo,
                    ci_high=hi,
                    paper_r=PAPER_R.get((e, v), float("nan")),
                    n_undefined=int(np.sum(~np.isfinite(r_s))),
                    predicted=p[idx],
                )
            )
    observed = {(r.variant, r.experiment): r.r for r in rows}
    tests = tuple(
        ProtocolTest(
            c,
            difference_test(
                boot[c.variant_a, c.experiment],
                boot[c.variant_b, c.experiment],
                observed[c.variant_a, c.experiment],
                observed[c.variant_b, c.experiment],
            ),
        )
        for c in PAPER_CLAIMS
        if (c.variant_a, c.experiment) in boot and (c.variant_b, c.experiment) in boot
    )
    return PaperProtocol(
        rows=tuple(rows),
        tests=tests,
        ceilings={e: noise_ceiling(obs, seed=seed) for e, obs in exps.items()},
        n_samples=samples.n_samples,
        seed=samples.seed,
        participants_resampled=tuple(samples.values),
    )
