"""Noise ceilings: the highest Pearson r any model could reach with an experiment's data.

Even the true per-problem probabilities would not correlate perfectly with data from a finite
sample of people. The ceiling is the expected r between the true values and the data,
sqrt(reliability), with reliability = var(true values) / var(observed values) (Spearman's
attenuation, 1904; Lage-Castellanos et al. 2019, PLoS Comput Biol 15:e1006397, for its use as a
model's ceiling). A model's r is read against it: r = .70 under a ceiling of .80 leaves little to
explain. How the reliability is estimated depends on what the data file holds:

* ``split-half``: one row per participant. The participants are split at random into halves,
  the halves' per-problem means correlated, the correlation stepped up to the whole sample by
  Spearman-Brown (2 r / (1 + r)), averaged over :data:`SPLITS` seeded splits.
* ``binomial``: shares of N people per problem (Exp 1). The sampling variance of a share is
  p (1 - p) / N, estimated without bias by p (1 - p) / (N - 1) from the observed share; the true
  values' variance is the observed variance less the mean sampling variance.
* ``bounded-rating``: means of N ratings on a 0-1 scale without the single ratings (Exp 2). The
  ratings' spread is not known; it is bounded: a variable in [0, 1] with mean m has variance at
  most m (1 - m) (Bhatia & Davis 2000, Amer Math Monthly 107:353). The mean's sampling variance
  is at most m (1 - m) / (N - 1) (the same unbiased form as above), so the estimate is a lower
  bound of the ceiling: the ceiling is at least this high whatever the ratings' spread.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogmodel.fitting.data import Observations
from cogmodel.fitting.stats import pearson_r

#: Random splits averaged by the split-half method.
SPLITS = 1000

METHODS = {
    "split-half": "split-half r over random halves of the participants, Spearman-Brown stepped up",
    "binomial": "binomial sampling variance p (1 - p) / (N - 1) of each share",
    "bounded-rating": (
        "lower bound: each rating's variance at most m (1 - m) (Bhatia-Davis), "
        "so the mean's at most m (1 - m) / (N - 1)"
    ),
}


@dataclass(frozen=True)
class NoiseCeiling:
    """An experiment's noise ceiling and how it was estimated (``method`` is a key of
    :data:`METHODS`); ``lower_bound`` says the ceiling is at least ``r``."""

    experiment: str
    r: float
    reliability: float
    method: str
    lower_bound: bool

    @property
    def description(self) -> str:
        return METHODS[self.method]


def _from_sampling_variance(obs: Observations, sampling_var: np.ndarray) -> float:
    """Reliability: 1 - mean sampling variance / observed variance across problems."""
    var = float(np.var(obs.value, ddof=1)) if obs.n_problems > 1 else 0.0
    if var <= 0.0:
        return float("nan")
    return float(np.clip(1.0 - np.mean(sampling_var) / var, 0.0, 1.0))


def split_half(responses: np.ndarray, splits: int = SPLITS, seed: int = 0) -> float:
    """Spearman-Brown reliability of per-problem means (participants x problems, NaN = unseen)."""
    rng = np.random.default_rng(seed)
    n = responses.shape[0]
    seen = ~np.isnan(responses)
    filled = np.where(seen, responses, 0.0)
    halves = np.argsort(rng.random((splits, n)), axis=1) < n // 2  # (splits, participants)
    means = []
    for mask in (halves, ~halves):
        m = mask.astype(float)
        with np.errstate(invalid="ignore", divide="ignore"):
            means.append((m @ filled) / (m @ seen))
    r = pearson_r(means[0], means[1])
    r = float(np.nanmean(r)) if np.isfinite(r).any() else float("nan")
    return float(np.clip(2.0 * r / (1.0 + r), 0.0, 1.0)) if np.isfinite(r) else float("nan")


def noise_ceiling(obs: Observations, seed: int = 0) -> NoiseCeiling:
    """The ceiling of one experiment, by the best method its data allow (module docstring)."""
    if obs.responses is not None and obs.responses.shape[0] >= 4:
        method, rel = "split-half", split_half(obs.responses, seed=seed)
    else:
        m = obs.value
        method = "binomial" if obs.kind == "binomial" else "bounded-rating"
        rel = _from_sampling_variance(obs, m * (1.0 - m) / np.maximum(obs.n - 1.0, 1.0))
    return NoiseCeiling(
        experiment=obs.experiment,
        r=float(np.sqrt(rel)) if np.isfinite(rel) else float("nan"),
        reliability=rel,
        method=method,
        lower_bound=method == "bounded-rating",
    )
