"""Bootstrap over problems (and participants): CIs for r and paired comparisons of variants.

One set of resamples is drawn per analysis and shared by every variant and experiment, so that
a comparison of two variants is paired: both are refitted on the very same resampled data.

Refitting in every sample is a grid search done as matrix algebra: the per-problem
log-likelihood on the parameter grid of :class:`~cogmodel.fitting.spec.FitSpec` is computed once;
a resample's log-likelihood on the whole grid is then (problem multiplicities) @ (grid matrix),
and its estimate is the argmax, found by branch and bound over blocks of the grid
(:func:`best_on_grid`: the same argmax, a tenth of the work on a grid with a nuisance axis).
When participants are resampled too, the data features change per
sample, and the product runs over (feature, problem) pairs instead. The grid's relative step in
beta is about 7% (see :data:`~cogmodel.fitting.spec.BETA_GRID`); r hardly moves within a step.
A fit of other parameters (a cost weight) is refitted on its spec's grid too, whose axes for
those parameters are coarse (:data:`~cogmodel.fitting.spec.EXTRA_GRID_POINTS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogmodel.fitting.data import Observations, columns_for
from cogmodel.fitting.spec import FitSpec
from cogmodel.fitting.stats import pearson_r

#: Samples per chunk of the vectorised refit (bounds memory at about chunk x grid floats).
CHUNK = 500
#: Grids with fewer points are searched by the whole product, larger ones by
#: :func:`best_on_grid`: a small product (the binomial's 1,210 points) costs less than the
#: bookkeeping, and its argmax is the plain product's to the last bit.
BRANCH_MIN_GRID = 5000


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
    p_rows = spec.grid_predictions.reshape(-1, obs.n_problems)[spec.grid_p_index]
    if obs.experiment in samples.values:  # participants resampled: the features change too
        coefs = spec.grid_coefs()  # (F, G, I)
        flat = coefs.transpose(0, 2, 1).reshape(-1, coefs.shape[1])  # (F * I, G)
        best = np.empty(samples.n_samples, dtype=int)
        for start in range(0, samples.n_samples, chunk):
            sl = slice(start, start + chunk)
            x = lik.features(values[sl], counts[sl]) * w[sl]  # (F, s, I)
            best[sl] = np.argmax(np.einsum("fsi->sfi", x).reshape(x.shape[1], -1) @ flat, axis=1)
    elif spec.grid_params.shape[0] < BRANCH_MIN_GRID:
        per_problem = spec.grid_loglik_obs().T  # (I, G)
        best = np.concatenate(
            [
                np.argmax(w[start : start + chunk] @ per_problem, axis=1)
                for start in range(0, samples.n_samples, chunk)
            ]
        )
    else:
        shape = (*spec.grid_predictions.shape[:2], lik.nuisance_grid().size)
        best = best_on_grid(w, spec.grid_loglik_obs().T, shape)
    r = pearson_r(p_rows[best], values, w)
    return BootstrapFit(spec.predictions.variant, obs.experiment, r, spec.grid_beta[best])


def best_on_grid(w: np.ndarray, per_problem: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """``np.argmax(w @ per_problem, axis=1)`` (the first maximum) without the whole product.

    ``w`` (samples x problems) is non-negative, ``per_problem`` (problems x grid) the grid's
    log-likelihoods, the grid ordered as ``shape`` = (first axis, betas, nuisance). Branch and
    bound: a block (all betas at one point of the other axes) can hold a sample's maximum only
    if the sample's weights times the block's per-problem maxima reach the best value found so
    far; the beta axis is where the log-likelihood moves least, so few blocks qualify (about 1%
    of the grid on the paper's data) and only those are multiplied out.
    """
    n_first, n_betas, n_nuis = shape
    n_samples, n_problems = w.shape
    # blocks[k] = the columns of block k = (first a, nuisance h), k = a * n_nuis + h
    cube = per_problem.reshape(n_problems, n_first, n_betas, n_nuis)
    blocks = np.ascontiguousarray(cube.transpose(1, 3, 0, 2).reshape(-1, n_problems, n_betas))
    upper = w @ cube.max(axis=2).reshape(n_problems, -1)  # (samples, blocks)
    # rounding: both sides are sums of the same non-negative weights times values
    slack = 1e-9 * (1.0 + w @ np.abs(per_problem).max(axis=1))
    first_g = (np.arange(n_first)[:, None] * n_betas * n_nuis + np.arange(n_nuis)).ravel()
    best_value = np.full(n_samples, -np.inf)
    best = np.zeros(n_samples, dtype=int)

    def visit(k: int, rows: np.ndarray) -> None:
        values = w[rows] @ blocks[k]  # (rows, betas)
        j = np.argmax(values, axis=1)
        v = values[np.arange(rows.size), j]
        g = first_g[k] + j * n_nuis
        better = (v > best_value[rows]) | ((v == best_value[rows]) & (g < best[rows]))
        best_value[rows[better]], best[rows[better]] = v[better], g[better]

    start = np.argmax(upper, axis=1)  # each sample's most promising block first
    for k in np.unique(start):
        visit(int(k), np.flatnonzero(start == k))
    needed = upper >= (best_value - slack)[:, None]
    needed[np.arange(n_samples), start] = False
    for k in np.flatnonzero(needed.any(axis=0)):
        visit(int(k), np.flatnonzero(needed[:, k]))
    return best


def human_r(a: Observations, b: Observations, samples: Resamples) -> np.ndarray:
    """Correlation of two experiments' data over their common problems, in every resample."""
    common = [p for p in a.problems if p in set(b.problems)]
    wa, va, _ = samples.data_for(a)
    wb, vb, _ = samples.data_for(b)
    ia = columns_for(a.problems, common)
    ib = columns_for(b.problems, common)
    w = np.minimum(wa[:, ia], wb[:, ib])  # the problem weight, or 0 where a side saw nobody
    return pearson_r(va[:, ia], vb[:, ib], w)


TEST_METHOD = (
    "bootstrap test of the difference d = r_a - r_b centred at the observed difference (Hall & "
    "Wilson 1991): two-sided p = (1 + #{|d* - d| >= |d|}) / (1 + B), one-sided p (H1: r_a > "
    "r_b) = (1 + #{d* - d >= d}) / (1 + B), over the B resamples in which both r are defined "
    "(Davison & Hinkley 1997, eq. 4.11); beside it the percentile p, the share of resamples with "
    "d* <= 0 (one-sided; two-sided twice the smaller tail), which is the p of inverting the "
    "percentile interval and most likely the paper's \"direct hypothesis testing with the "
    'bootstrap samples"'
)


@dataclass(frozen=True)
class DifferenceTest:
    """A bootstrap test of r_a - r_b (:data:`TEST_METHOD`); ``identical`` when the two
    variants' r agree in the data and in every resample (nothing to test: the p-values are NaN).
    """

    r_diff: float
    ci_low: float
    ci_high: float
    p_two_sided: float
    p_one_sided: float
    p_percentile_two_sided: float
    p_percentile_one_sided: float
    n_used: int
    identical: bool


#: Correlations closer than this are equal: their difference is rounding (the same fit reached
#: through other arithmetic differs by about 1e-16, of either sign).
R_TIE = 1e-12


def difference_test(
    r_a: np.ndarray, r_b: np.ndarray, observed_a: float, observed_b: float, level: float = 0.95
) -> DifferenceTest:
    """Test r_a > r_b from paired bootstrap samples of both r (see :data:`TEST_METHOD`).

    Under the null of no difference the centred difference d* - d spreads like d itself, so the
    share of resamples whose centred difference is at least as extreme as the observed d is the
    p-value; the percentile p instead asks how often the resampled difference is not positive
    (the two disagree when the resampled differences are skewed). Resamples where either r is
    undefined are left out (``n_used`` counts the others).
    """
    r_a, r_b = np.asarray(r_a, float), np.asarray(r_b, float)
    if r_a.shape != r_b.shape:
        raise ValueError("a paired test needs both r on the same resamples")
    d = float(observed_a - observed_b)
    diff = r_a - r_b
    used = diff[np.isfinite(diff)]
    lo, hi = percentile_ci(diff, level)
    same = bool(
        np.isclose(observed_a, observed_b, rtol=0.0, atol=R_TIE)
        and np.array_equal(np.isnan(r_a), np.isnan(r_b))
        and np.allclose(used, 0.0, rtol=0.0, atol=R_TIE)
    )
    nan = float("nan")
    if same or used.size == 0 or not np.isfinite(d):
        return DifferenceTest(d, lo, hi, nan, nan, nan, nan, int(used.size), same)
    n = 1 + used.size
    centred = used - d
    below, above = float(np.mean(used <= 0.0)), float(np.mean(used >= 0.0))
    return DifferenceTest(
        r_diff=d,
        ci_low=lo,
        ci_high=hi,
        p_two_sided=float((1 + np.sum(np.abs(centred) >= abs(d))) / n),
        p_one_sided=float((1 + np.sum(centred >= d)) / n),
        p_percentile_two_sided=min(1.0, 2.0 * min(below, above)),
        p_percentile_one_sided=below,
        n_used=int(used.size),
        identical=same,
    )


@dataclass(frozen=True)
class Comparison:
    """Paired bootstrap test of whether variant a correlates better with the data than b
    (the p-values as in :class:`DifferenceTest`)."""

    experiment: str
    variant_a: str
    variant_b: str
    r_diff: float
    ci_low: float
    ci_high: float
    p_two_sided: float
    p_one_sided: float
    p_percentile_one_sided: float
    identical: bool


def compare(a: BootstrapFit, b: BootstrapFit, r_a: float, r_b: float) -> Comparison:
    """r_diff = r_a - r_b on the data, its percentile CI and :func:`difference_test`'s p-values
    (one-sided: H1 r_a > r_b). Both variants must be refitted on the same resamples."""
    if a.experiment != b.experiment or a.r.shape != b.r.shape:
        raise ValueError("a paired comparison needs both variants refitted on the same samples")
    t = difference_test(a.r, b.r, r_a, r_b)
    return Comparison(
        experiment=a.experiment,
        variant_a=a.variant,
        variant_b=b.variant,
        r_diff=t.r_diff,
        ci_low=t.ci_low,
        ci_high=t.ci_high,
        p_two_sided=t.p_two_sided,
        p_one_sided=t.p_one_sided,
        p_percentile_one_sided=t.p_percentile_one_sided,
        identical=t.identical,
    )
