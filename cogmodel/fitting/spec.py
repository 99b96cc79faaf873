"""What a fit needs: one variant against one experiment under one likelihood (:class:`FitSpec`).

``FitSpec.free`` names the free parameters (default: beta, and the lapse if asked); every other
declared parameter stays at the variant's value. The spec evaluates P(one hand) and the
per-problem log-likelihood at a parameter vector, and holds the parameter grid shared by the
start of every fit and by the bootstrap.

Two paths, one interface. Beta alone, or beta and lapse (the *beta path*): the grid is
:data:`BETA_GRID` (x :data:`LAPSE_GRID`). Any other set (cost weights, the effort unit, beta
fixed): the grid adds a coarse axis per extra parameter (see :func:`extra_axis`), and the
predictions at each parameter vector are re-scored from the surviving outcomes
(:meth:`~cogmodel.model.choice.VariantPredictions.with_values`).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol

import numpy as np

from cogmodel.errors import CogmodelError
from cogmodel.fitting.data import Observations, columns_for
from cogmodel.fitting.likelihood import Likelihood, clip, likelihood_for
from cogmodel.model.choice import BETA, LAPSE, mix_lapse
from cogmodel.model.parameters import BETA_MAX, Parameter, qualify, short

#: Grid of temperatures: 0 (all solutions equally likely) and 120 log-spaced values up to BETA_MAX.
BETA_GRID = np.concatenate([[0.0], np.geomspace(0.01, BETA_MAX, 120)])
#: Grid of lapse rates for fits with a lapse (start grid and bootstrap): steps of 0.1 up to 0.9,
#: so the bootstrap reaches the large lapses that variants predicting exactly 0 or 1 fit
#: (the old grid stopped at 0.5); :func:`~cogmodel.fitting.optimise.refine` and the optimiser
#: go between the steps.
LAPSE_GRID = np.linspace(0.0, 0.9, 10)
#: The fit's upper bound of the lapse (the rule accepts 1): at lapse 1 beta is not identifiable.
LAPSE_MAX = 0.99
#: Points of the start grid per extra parameter (neither beta nor the lapse, or the lapse beside
#: one), by how many extra parameters are free: the grid is their product times BETA_GRID.
EXTRA_GRID_POINTS = {1: 11, 2: 4}
EXTRA_GRID_POINTS_MANY = 3
#: The parameter sets fitted on the original path: grid + refine + statsmodels.
BETA_PATHS = (("choice.beta",), ("choice.beta", "choice.lapse"))
OPTIMIZER = "statsmodels GenericLikelihoodModel, scipy L-BFGS-B (bounded)"


class Predictions(Protocol):
    """What the fitting needs from a variant (``cogmodel.model.choice.VariantPredictions``)."""

    variant: str
    problems: tuple[int, ...]

    def p_one(self, betas: np.ndarray | float | None = None) -> np.ndarray: ...

    def with_lapse(self, lapse: float) -> Predictions: ...

    def with_values(self, values: Mapping[str, float]) -> Predictions: ...

    def parameters(self) -> dict[str, Parameter]: ...

    def values(self) -> dict[str, float]: ...


def uses_lapse(predictions: Predictions) -> bool:
    """A variant whose choice rule has a non-zero lapse fits it as a free parameter."""
    return float(getattr(getattr(predictions, "rule", None), "lapse", 0.0) or 0.0) > 0.0


def extra_axis(param: Parameter, points: int) -> np.ndarray:
    """Start-grid values of a parameter other than beta: the lapse on [0, 0.9] as
    :data:`LAPSE_GRID`; others evenly over their bounds (log-spaced for a positive scale such as
    the effort unit, whose bounds span more than a factor of 10)."""
    if param is LAPSE or param.name == "lapse":
        return np.linspace(0.0, LAPSE_GRID[-1], points)
    if param.lower > 0 and param.upper / param.lower > 10:
        return np.geomspace(param.lower, param.upper, points)
    return np.linspace(param.lower, param.upper, points)


@dataclass(frozen=True, eq=False)
class FitSpec:
    """One variant against one experiment's data under one likelihood: what any fit needs.

    ``free`` names the fitted parameters (qualified, ``"cost.fall"``, or ``beta``/``lapse``);
    None means beta, plus the lapse when ``fit_lapse``. Afterwards ``free`` holds qualified names
    (beta first, then the lapse, then the rest in the variant's order) and ``fit_lapse`` says
    whether the lapse is among them. The other parameters keep the values in ``predictions``.
    """

    predictions: Predictions
    observations: Observations
    likelihood: Likelihood
    fit_lapse: bool = False
    free: tuple[str, ...] | None = None
    #: P(one) at lapse 0 by the other parameter values (general path): optimisers and profiles
    #: re-evaluate the same costs and beta with many lapses, and the mix itself is cheap.
    _p_cache: dict[tuple, np.ndarray] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        if self.free is None:
            free: tuple[str, ...] = ("choice.beta",) + (("choice.lapse",) if self.fit_lapse else ())
        else:
            free = tuple(qualify(n) for n in self.free)
        known = self.declared
        unknown = [n for n in free if n not in known]
        if unknown or len(set(free)) != len(free):
            what = f"unknown {', '.join(unknown)}" if unknown else f"repeated names in {free}"
            raise CogmodelError(
                f"variant {self.predictions.variant}: cannot fit {what}; "
                f"its parameters: {', '.join(known)}"
            )
        if "choice.beta" in free and "cost.unit" in free:
            raise CogmodelError(
                f"variant {self.predictions.variant}: beta and cost.unit cannot both be free "
                "(the cost unit only rescales beta); fix one of them"
            )
        first = ["choice.beta", "choice.lapse"]
        order = first + [n for n in known if n not in first]
        free = tuple(sorted(free, key=order.index))
        object.__setattr__(self, "free", free)
        object.__setattr__(self, "fit_lapse", "choice.lapse" in free)

    @property
    def declared(self) -> dict[str, Parameter]:
        """The variant's declared parameters by qualified name (the rule's alone without one)."""
        if hasattr(self.predictions, "parameters"):
            return self.predictions.parameters()
        return {"choice.beta": BETA, "choice.lapse": LAPSE}

    @property
    def beta_path(self) -> bool:
        """Beta, or beta and lapse: the original grid + refine path (and its exact numbers)."""
        return self.free in BETA_PATHS

    @property
    def fixed(self) -> dict[str, float]:
        """The values of the declared parameters that are not free, by short name."""
        values = self.predictions.values() if hasattr(self.predictions, "values") else {}
        return {short(n): v for n, v in values.items() if n not in (self.free or ())}

    def fixing(self, name: str, value: float) -> FitSpec:
        """This spec with free parameter ``name`` fixed at ``value`` (for a profile)."""
        full = qualify(name)
        sub = FitSpec(
            self.predictions.with_values({full: value}),
            self.observations,
            self.likelihood,
            free=tuple(n for n in self.free or () if n != full),
        )
        if full == "choice.lapse" and self.beta_path:  # same lapse-0 predictions (p_beta)
            object.__setattr__(sub, "_p_cache", self._p_cache)
        return sub

    @cached_property
    def columns(self) -> np.ndarray:
        return columns_for(
            self.predictions.problems,
            self.observations.problems,
            f"the predictions of variant {self.predictions.variant}",
        )

    @property
    def param_names(self) -> tuple[str, ...]:
        """Names of the parameter vector: the free ones (short names), then the nuisance."""
        names = tuple(short(n) for n in self.free or ())
        return names + ((self.likelihood.nuisance,) if self.likelihood.nuisance else ())

    def _bound(self, name: str) -> tuple[float, float]:
        return (0.0, LAPSE_MAX) if name == "choice.lapse" else self.declared[name].bounds

    @property
    def bounds(self) -> list[tuple[float, float]]:
        b = [self._bound(n) for n in self.free or ()]
        return b + ([self.likelihood.nuisance_bounds] if self.likelihood.nuisance else [])

    def _predict_general(self, params: np.ndarray) -> np.ndarray:
        """P(one) with every free parameter set (clipped into its bounds: numerical derivatives
        step just outside them); a free lapse is mixed in after the cached lapse-0 prediction."""
        free = self.free or ()
        values = {
            n: float(np.clip(v, *self._bound(n)))
            for n, v in zip(free, params, strict=False)
            if n != "choice.beta"
        }
        beta = float(params[0]) if free and free[0] == "choice.beta" else None
        lapse = values.pop("choice.lapse", None)
        key = (tuple(values.items()), beta)
        p = self._p_cache.get(key)
        if p is None:
            at = values | ({} if lapse is None else {"choice.lapse": 0.0})
            p = self.predictions.with_values(at).p_one(beta)[0, self.columns]
            if len(self._p_cache) > 1000:
                self._p_cache.clear()
            self._p_cache[key] = p
        return p if lapse is None else mix_lapse(p, lapse)

    @cached_property
    def rule_lapse(self) -> float | None:
        """The lapse of the predictions' rule, or None if the rule has none (read once: every
        prediction on the beta path asks)."""
        if hasattr(self.predictions, "values"):
            return self.predictions.values().get("choice.lapse")
        return getattr(getattr(self.predictions, "rule", None), "lapse", None)

    def p_beta(self, betas: np.ndarray, lapse: float | None) -> np.ndarray:
        """P(one) on the beta path, shape (n_betas, n_problems), at ``lapse`` (None: the rule
        has none). The lapse-0 prediction is cached by beta and the lapse mixed in after it
        (the rule's own mix, :func:`~cogmodel.model.choice.mix_lapse`): profiles, derivatives
        and the start grid re-evaluate the same betas under many lapses."""
        betas = np.atleast_1d(np.asarray(betas, dtype=float))
        if lapse is None:
            return self.predictions.p_one(betas)[:, self.columns]
        key = ("lapse 0", betas.tobytes())
        p = self._p_cache.get(key)
        if p is None:
            p = self._lapse_free.p_one(betas)[:, self.columns]
            if len(self._p_cache) > 1000:
                self._p_cache.clear()
            self._p_cache[key] = p
        return mix_lapse(p, lapse)

    @cached_property
    def _lapse_free(self) -> Predictions:
        """The predictions at lapse 0 (made once, not at each beta the optimisers try)."""
        return self.predictions.with_lapse(0.0)

    def predict(self, params: np.ndarray) -> np.ndarray:
        """P(one hand) for each observed problem at ``params``."""
        if not self.beta_path:
            return self._predict_general(params)
        # numerical derivatives step just outside the bounds; the rule rejects a negative lapse
        lapse = float(np.clip(params[1], 0.0, 1.0)) if self.fit_lapse else self.rule_lapse
        return self.p_beta(np.array([float(params[0])]), lapse)[0]

    def nuisance(self, params: np.ndarray) -> float:
        return float(params[-1]) if self.likelihood.nuisance else 0.0

    @cached_property
    def _data_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """The likelihood's data features and constant (the optimisers call loglikeobs often)."""
        obs, lik = self.observations, self.likelihood
        return lik.features(obs.value, obs.n), lik.constant(obs.value, obs.n)

    def loglikeobs(self, params: np.ndarray) -> np.ndarray:
        """Log-likelihood of each observation at ``params``
        (:func:`~cogmodel.fitting.likelihood.loglik_obs` with the cached data terms)."""
        x, const = self._data_terms
        c = self.likelihood.coefs(clip(self.predict(params)), self.nuisance(params))
        return (x * c).sum(axis=0) + const

    # -- the parameter grid, shared by the start of every fit and by the bootstrap ------------
    @cached_property
    def extra_grid(self) -> dict[str, np.ndarray]:
        """Start-grid axes of the free parameters other than beta (general path only)."""
        extra = [n for n in self.free or () if n != "choice.beta"]
        points = EXTRA_GRID_POINTS.get(len(extra), EXTRA_GRID_POINTS_MANY)
        return {n: extra_axis(self.declared[n], points) for n in extra}

    @property
    def grid_betas_axis(self) -> np.ndarray | None:
        """The grid's beta values; None when beta is fixed (the rule's own beta)."""
        return BETA_GRID if "choice.beta" in (self.free or ()) else None

    @cached_property
    def grid_predictions(self) -> np.ndarray:
        """P(one) on the grid, shape (n_lapses or n_combinations, n_betas, n_problems)."""
        if not self.beta_path:
            names = list(self.extra_grid)
            combos = itertools.product(*self.extra_grid.values())
            return np.stack(
                [
                    self.predictions.with_values(dict(zip(names, c, strict=True))).p_one(
                        self.grid_betas_axis
                    )[:, self.columns]
                    for c in combos
                ]
            )
        if not self.fit_lapse:
            return self.predictions.p_one(BETA_GRID)[None, :, self.columns]
        return np.stack([self.p_beta(BETA_GRID, float(lp)) for lp in LAPSE_GRID])

    @cached_property
    def grid_params(self) -> np.ndarray:
        """Every grid point as a parameter vector, shape (G, n_params); nuisance varies fastest."""
        if not self.beta_path:
            return self._general_grid_params()
        lapses = LAPSE_GRID if self.fit_lapse else np.zeros(1)
        axes = [lapses, BETA_GRID, self.likelihood.nuisance_grid()]
        mesh = np.meshgrid(*axes, indexing="ij")
        lapse, beta, nuis = (m.ravel() for m in mesh)
        cols = [beta] + ([lapse] if self.fit_lapse else [])
        cols += [nuis] if self.likelihood.nuisance else []
        return np.column_stack(cols)

    def _general_grid_params(self) -> np.ndarray:
        combos = np.array(list(itertools.product(*self.extra_grid.values())), dtype=float)
        combos = combos.reshape(len(combos), len(self.extra_grid))
        betas = self.grid_betas_axis
        n_beta = 1 if betas is None else betas.size
        nuis = self.likelihood.nuisance_grid()
        c, b, h = np.meshgrid(np.arange(len(combos)), np.arange(n_beta), nuis, indexing="ij")
        cols = [] if betas is None else [betas[b.ravel()]]
        cols += list(combos[c.ravel()].T)
        cols += [h.ravel()] if self.likelihood.nuisance else []
        return np.column_stack(cols) if cols else np.empty((c.size, 0))

    @property
    def grid_size(self) -> int:
        """Grid points times problems, the measure of a fit's work (:func:`analyse` sorts by it)."""
        return self.grid_params.shape[0] * len(self.columns)

    @property
    def grid_beta(self) -> np.ndarray:
        """The beta of every grid point (the fixed beta everywhere when beta is not free)."""
        if "choice.beta" in (self.free or ()):
            return self.grid_params[:, 0]
        return np.full(self.grid_params.shape[0], self.predictions.values()["choice.beta"])

    def beta_of(self, params: np.ndarray) -> float:
        """Beta at a parameter vector (the fixed one when beta is not free)."""
        if "choice.beta" in (self.free or ()):
            return float(params[0])
        return float(self.predictions.values()["choice.beta"])

    def describe_grid(self) -> str:
        """The start grid in words, for a fit's record."""
        parts = []
        if "choice.beta" in (self.free or ()):
            parts.append(f"beta: 0 and 120 log-spaced in [0.01, {BETA_MAX:g}]")
        if self.beta_path and self.fit_lapse:
            parts.append(f"lapse: {LAPSE_GRID.size} in [0, {LAPSE_GRID[-1]:g}]")
        for n, axis in ({} if self.beta_path else self.extra_grid).items():
            parts.append(f"{short(n)}: {axis.size} in [{axis[0]:g}, {axis[-1]:g}]")
        if self.likelihood.nuisance:
            g = self.likelihood.nuisance_grid()
            parts.append(f"{self.likelihood.nuisance}: {g.size} in [{g[0]:.3g}, {g[-1]:.3g}]")
        then = "refined around the best point (refine)" if self.beta_path else "best point"
        return "; ".join(parts) + f"; start: {then}"

    @property
    def optimizer(self) -> str:
        start = "grid + refine" if self.beta_path else "grid"
        return f"{OPTIMIZER}, start from {start}"

    def grid_coefs(self) -> np.ndarray:
        """Likelihood coefficients on the grid, shape (F, G, n_problems).

        Computed on each call, not kept: it is the largest array of a fit (7 MB on average, 535
        MB over the 78 fits of ``cogmodel reproduce``, most of its peak memory when kept), and
        only the grid's log-likelihoods and a participant bootstrap read it, once each.
        Computed once per distinct prediction (about half of the grid's: saturated and clipped
        ones repeat), then spread: the coefficients are elementwise in (p, nuisance), so the
        values are the same, and a rating fit's 1.7 million ``betaln`` were a third of its time."""
        p = clip(self.grid_predictions)  # (L, B, I)
        distinct, where = np.unique(p, return_inverse=True)
        nuis = self.likelihood.nuisance_grid()
        c = self.likelihood.coefs(distinct[:, None], nuis[None, :])  # (F, U, H)
        c = c[:, where.reshape(p.shape)]  # (F, L, B, I, H)
        return c.transpose(0, 1, 2, 4, 3).reshape(c.shape[0], -1, p.shape[-1])

    @cached_property
    def grid_p_index(self) -> np.ndarray:
        """For each grid point, the row of ``grid_predictions`` reshaped to (L * B, I)."""
        n_nuis = self.likelihood.nuisance_grid().size
        n_rows = self.grid_predictions.shape[0] * self.grid_predictions.shape[1]
        return np.arange(n_rows * n_nuis) // n_nuis

    def grid_loglik_obs(self) -> np.ndarray:
        """Per-problem log-likelihood on the grid, shape (G, n_problems); read-only."""
        return self._grid_loglik

    @cached_property
    def _grid_loglik(self) -> np.ndarray:
        """Computed once: the fit, the cross-validation and the bootstrap all start from it."""
        obs = self.observations
        x = self.likelihood.features(obs.value, obs.n)
        ll = np.einsum("fi,fgi->gi", x, self.grid_coefs()) + self.likelihood.constant(
            obs.value, obs.n
        )
        ll.flags.writeable = False
        return ll


def make_spec(
    predictions: Predictions,
    observations: Observations,
    method: str = "ml",
    fit_lapse: bool | None = None,
    free: Sequence[str] | None = None,
) -> FitSpec:
    """The spec for a variant and an experiment; the likelihood follows the data kind.

    ``free`` names the parameters to fit (default: beta); ``fit_lapse`` True adds the lapse,
    None adds it only when ``free`` is not given and the variant's rule has a lapse.
    """
    if free is None:
        lapse = uses_lapse(predictions) if fit_lapse is None else fit_lapse
        return FitSpec(
            predictions=predictions,
            observations=observations,
            likelihood=likelihood_for(observations.kind, method),
            fit_lapse=lapse,
        )
    names = tuple(qualify(n) for n in free)
    if fit_lapse and "choice.lapse" not in names:
        names += ("choice.lapse",)
    return FitSpec(
        predictions=predictions,
        observations=observations,
        likelihood=likelihood_for(observations.kind, method),
        free=names,
    )
