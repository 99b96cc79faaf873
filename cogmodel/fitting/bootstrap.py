"""Bootstrap over problems (and participants): CIs for r and paired comparisons of variants.

One set of resamples is drawn per analysis and shared by every variant and experiment, so that
a comparison of two variants is paired: both are refitted on the very same resampled data.

Refitting in every sample is a grid search done as matrix algebra: the per-problem
log-likelihood on the parameter grid of :class:`~cogmodel.fitting.fit.FitSpec` is computed once;
a resample's log-likelihood on the whole grid is then (problem multiplicities) @ (grid matrix),
and its estimate is the argmax. When participants are resampled too, the data features change per
sample, and the product runs over (feature, problem) pairs instead. The grid's relative step in
beta is about 7% (see :data:`~cogmodel.fitting.fit.BETA_GRID`); r hardly moves within a step.
A fit of other parameters (a cost weight) is refitted on its spec's grid too, whose axes for
those parameters are coarse (:data:`~cogmodel.fitting.fit.EXTRA_GRID_POINTS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogmodel.fitting.data import Observations, columns_for
from cogmodel.fitting.fit import FitSpec, pearson_r

#: Samples per chunk of the vectorised refit (bounds memory at about chunk x grid floats).
CHUNK = 500


@dataclass(frozen=True, eq=False)
class Resamples:
    """Bootstrap resamples of problems, and of each experiment's participants if it has them.

    ``weights[s, j]`` is how often problem ``problems[j]`` occurs in sample ``s``. For an
    experiment with per-participant data, ``values[exp]`` and ``counts[exp]`` hold every sample's
    re-aggregated value and participant count per problem (in the experiment's problem order).
    """

    problems: tuple[int, ...]
    weights: np.ndarray
    seed: int
    values: dict[str, np.ndarray]
    counts: dict[str, np.ndarray]

    @property
    def n_samples(self) -> int:
        return self.weights.shape[0]

    def weights_for(self, obs: Observations) -> np.ndarray:
        return self.weights[:, columns_for(self.problems, obs.problems, "the resampled problems")]

    def data_for(self, obs: Observations) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-sample (weights, values, counts) of one experiment, each (n_samples, n_problems).

        A problem that no resampled participant saw gets weight 0 in that sample.
        """
        w = self.weights_for(obs)
        if obs.experiment not in self.values:
            shape = w.shape
            return w, np.broadcast_to(obs.value, shape), np.broadcast_to(obs.n, shape)
        counts = self.counts[obs.experiment]
        seen = counts > 0
        values = np.where(seen, self.values[obs.experiment], 0.0)
        return np.where(seen, w, 0.0), values, np.where(seen, counts, 1.0)


def _multiplicities(rng: np.random.Generator, n_samples: int, n: int) -> np.ndarray:
    """Counts of each of n items in n_samples draws of n with replacement, shape (S, n)."""
    picks = rng.integers(0, n, size=(n_samples, n))
    out = np.zeros((n_samples, n))
    np.add.at(out, (np.arange(n_samples)[:, None], picks), 1.0)
    return out


def draw(
    experiments: dict[str, Observations],
    n_samples: int = 10_000,
    seed: int = 0,
    participants: bool = True,
) -> Resamples:
    """Resample problems with replacement (and participants within each experiment that has them).

    Draws happen in a fixed order from ``numpy.random.default_rng(seed)``: problems first, then
    each experiment's participants in the order of ``experiments``. Same seed, same samples.
    """
    if n_samples < 1:
        raise ValueError(f"the bootstrap needs at least one sample, got {n_samples}")
    rng = np.random.default_rng(seed)
    problems = tuple(sorted({p for obs in experiments.values() for p in obs.problems}))
    weights = _multiplicities(rng, n_samples, len(problems))
    values: dict[str, np.ndarray] = {}
    counts: dict[str, np.ndarray] = {}
    for name, obs in experiments.items():
        if obs.responses is None or not participants:
            continue
        seen = ~np.isnan(obs.responses)
        m = _multiplicities(rng, n_samples, obs.responses.shape[0])
        counts[name] = m @ seen
        with np.errstate(invalid="ignore", divide="ignore"):
            values[name] = (m @ np.where(seen, obs.responses, 0.0)) / counts[name]
    return Resamples(problems, weights, seed, values, counts)


@dataclass(frozen=True, eq=False)
class BootstrapFit:
    """One variant and experiment refitted in every resample."""

    variant: str
    experiment: str
    r: np.ndarray
    beta: np.ndarray

    def ci(self, level: float = 0.95) -> tuple[float, float]:
        return percentile_ci(self.r, level)


def percentile_ci(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Percentile interval, ignoring samples where the statistic is undefined (NaN)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return float("nan"), float("nan")
    tail = 50.0 * (1.0 - level)
    lo, hi = np.percentile(finite, [tail, 100.0 - tail])
    return float(lo), float(hi)


def refit(spec: FitSpec, samples: Resamples, chunk: int = CHUNK) -> BootstrapFit:
    """Refit ``spec`` on the grid in every resample; r is weighted by problem multiplicity."""
    obs, lik = spec.observations, spec.likelihood
    w, values, counts = samples.data_for(obs)
    resampled_data = obs.experiment in samples.values
    p_rows = spec.grid_predictions.reshape(-1, obs.n_problems)[spec.grid_p_index]
    betas = spec.grid_beta
    coefs = spec.grid_coefs  # (F, G, I)
    flat = coefs.transpose(0, 2, 1).reshape(-1, coefs.shape[1])  # (F * I, G)
    per_problem = None if resampled_data else spec.grid_loglik_obs().T  # (I, G)
    r = np.empty(samples.n_samples)
    beta = np.empty(samples.n_samples)
    for start in range(0, samples.n_samples, chunk):
        sl = slice(start, start + chunk)
        if per_problem is None:
            x = lik.features(values[sl], counts[sl]) * w[sl]  # (F, s, I)
            ll = np.einsum("fsi->sfi", x).reshape(x.shape[1], -1) @ flat
        else:
            ll = w[sl] @ per_problem
        best = np.argmax(ll, axis=1)
        r[sl] = pearson_r(p_rows[best], values[sl], w[sl])
        beta[sl] = betas[best]
    return BootstrapFit(spec.predictions.variant, obs.experiment, r, beta)


def human_r(a: Observations, b: Observations, samples: Resamples) -> np.ndarray:
    """Correlation of two experiments' data over their common problems, in every resample."""
    common = [p for p in a.problems if p in set(b.problems)]
    wa, va, _ = samples.data_for(a)
    wb, vb, _ = samples.data_for(b)
    ia = columns_for(a.problems, common)
    ib = columns_for(b.problems, common)
    w = np.minimum(wa[:, ia], wb[:, ib])  # the problem weight, or 0 where a side saw nobody
    return pearson_r(va[:, ia], vb[:, ib], w)


@dataclass(frozen=True)
class Comparison:
    """Paired bootstrap test of whether variant a correlates better with the data than b."""

    experiment: str
    variant_a: str
    variant_b: str
    r_diff: float
    ci_low: float
    ci_high: float
    p_value: float


def compare(a: BootstrapFit, b: BootstrapFit, r_a: float, r_b: float) -> Comparison:
    """r_diff = r_a - r_b on the data; p = share of samples in which a's r is not above b's.

    A sample where either r is undefined counts as "not above" (conservative).
    """
    if a.experiment != b.experiment or a.r.shape != b.r.shape:
        raise ValueError("a paired comparison needs both variants refitted on the same samples")
    diff = a.r - b.r
    lo, hi = percentile_ci(diff)
    above = np.isfinite(diff) & (diff > 0)
    return Comparison(
        experiment=a.experiment,
        variant_a=a.variant,
        variant_b=b.variant,
        r_diff=float(r_a - r_b),
        ci_low=lo,
        ci_high=hi,
        p_value=float(1.0 - above.mean()),
    )
