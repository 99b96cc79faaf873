"""Report figures: per-problem bars (like the paper's Fig. 2), a variants x experiments scatter
(like its Fig. 4) and keyframe drawings of the plans of three problems.

matplotlib's object API (no pyplot state, nothing shown). Figures are returned, not saved:
:func:`cogmodel.fileio.save_figure` writes them with fixed metadata, so the same run gives
the same bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
from matplotlib.figure import Figure
from matplotlib.transforms import offset_copy
from statsmodels.stats.proportion import proportion_confint

from cogmodel.fitting import Analysis, Observations
from cogmodel.model.outcome import PlanOutcome
from cogmodel.model.predict import ModelRun
from cogmodel.report.plan_drawing import plan_figure
from cogmodel.scene import ProblemSet

#: One colour per experiment, in run order (the paper's red for the lab, blue for online).
EXPERIMENT_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b")
MODEL_COLOUR = "#7f7f7f"


def _colour(i: int) -> str:
    return EXPERIMENT_COLOURS[i % len(EXPERIMENT_COLOURS)]


def data_interval(obs: Observations) -> np.ndarray | None:
    """95% error bars per problem (below, above): the Wilson interval of a binomial share, a
    normal interval of a mean rating when the participants' ratings are known, else None."""
    if obs.kind == "binomial":
        lo, hi = proportion_confint(obs.value * obs.n, obs.n, alpha=0.05, method="wilson")
        return np.vstack([obs.value - lo, hi - obs.value])
    if obs.responses is not None:
        half = 1.96 * np.nanstd(obs.responses, axis=0, ddof=1) / np.sqrt(obs.n)
        return np.vstack([np.minimum(half, obs.value), np.minimum(half, 1.0 - obs.value)])
    return None


#: The paper's model, shown in the per-problem figure beside the best variant by CV.
PAPER_MODEL = "full-efficient"
BEST_COLOUR = "#bcbd22"


def shown_variants(analysis: Analysis, experiment: str) -> list[str]:
    """The variants the per-problem figure shows: the paper's model (if run) and the best by
    cross-validated log-likelihood (once if they are the same)."""
    names = [PAPER_MODEL] if PAPER_MODEL in analysis.variants else []
    best = analysis.best_cv(experiment).variant
    return names + ([best] if best not in names else [])


def problem_bars(analysis: Analysis) -> Figure:
    """Per experiment: the data per problem (95% intervals, :func:`data_interval`) beside the
    fitted predictions of the paper's model and of the best variant by CV log-likelihood."""
    names = list(analysis.experiments)
    fig = Figure(figsize=(14, 3.4 * len(names)))
    axes = fig.subplots(len(names), 1, squeeze=False)
    for i, (ax, name) in enumerate(zip(axes[:, 0], names, strict=True)):
        obs = analysis.experiments[name]
        shown = shown_variants(analysis, name)
        width = 0.8 / (1 + len(shown))
        x = np.arange(obs.n_problems)
        err = data_interval(obs)
        what = "Wilson 95% CI" if obs.kind == "binomial" else "95% CI"
        ax.bar(
            x - 0.4 + width / 2,
            obs.value,
            width,
            color=_colour(i),
            edgecolor="black",
            linewidth=0.6,
            label=f"{name} data, n = {int(obs.n.max())}"
            + (f" ({what})" if err is not None else " (no interval: single ratings unknown)"),
            yerr=err,
            error_kw={"ecolor": "#444444", "elinewidth": 1.0},
        )
        titles = []
        for k, v in enumerate(shown):
            f = analysis.fits[v, name]
            role = "paper's model" if v == PAPER_MODEL else "best by CV"
            if v == PAPER_MODEL and v == analysis.best_cv(name).variant:
                role += ", best by CV"
            lapse = "" if np.isnan(f.lapse) else f", lapse = {f.lapse:.2f}"
            ax.bar(
                x - 0.4 + width * (k + 1.5),
                f.predicted,
                width,
                color=(MODEL_COLOUR, BEST_COLOUR)[k % 2],
                edgecolor="black",
                linewidth=0.6,
                label=f"{v} ({role}; fitted beta = {f.beta:.2f}{lapse})",
            )
            titles.append(f"{v} r = {f.r:.2f}, CV r = {analysis.cv[v, name].r:.2f}")
        ax.set_xticks(x, [str(p) for p in obs.problems])
        ax.set_xlim(-0.7, obs.n_problems - 0.3)
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("P(one hand)")
        ax.set_title(f"{name}: " + "; ".join(titles), loc="left")
        ax.legend(loc="upper right", frameon=False, fontsize=8)
        ax.spines[["top", "right"]].set_visible(False)
    axes[-1, 0].set_xlabel("problem")
    fig.tight_layout()
    return fig


def scatter_grid(analysis: Analysis) -> Figure:
    """Rows: experiments; columns: variants; each panel data against fitted prediction, points
    labelled by problem, with r and its 95% bootstrap percentile interval."""
    exps, variants = list(analysis.experiments), list(analysis.variants)
    fig = Figure(figsize=(2.4 * len(variants), 2.5 * len(exps)))
    axes = fig.subplots(len(exps), len(variants), squeeze=False, sharex=True, sharey=True)
    for i, e in enumerate(exps):
        for j, v in enumerate(variants):
            ax = axes[i, j]
            f = analysis.fits[v, e]
            lo, hi = analysis.boot[v, e].ci()
            ax.plot([0, 1], [0, 1], color="#cccccc", linewidth=0.8, zorder=0)
            ax.scatter(f.predicted, f.observed, s=12, color=_colour(i), edgecolor="black", lw=0.3)
            beside = offset_copy(ax.transData, fig=fig, x=2, y=2, units="points")
            for pid, px, py in zip(f.problems, f.predicted, f.observed, strict=True):
                ax.text(px, py, str(pid), transform=beside, fontsize=5)
            ax.text(
                0.04,
                0.96,
                f"r = {f.r:.2f}\n95% CI [{lo:.2f}, {hi:.2f}]",
                transform=ax.transAxes,
                va="top",
                fontsize=8,
            )
            ax.set_xlim(-0.02, 1.02)
            ax.set_ylim(-0.02, 1.02)
            if i == 0:
                ax.set_title(v, fontsize=9)
            if j == 0:
                ax.set_ylabel(f"{e}: data", fontsize=9)
            if i == len(exps) - 1:
                ax.set_xlabel("model", fontsize=9)
            ax.tick_params(labelsize=7)
    fig.suptitle("data against fitted prediction; r with its 95% bootstrap percentile CI", size=9)
    # margins in inches, set once: tight_layout would draw the whole figure (its ~1,000 labels)
    # only to measure it, which took a third of the warm report's figure time
    w, h = fig.get_size_inches()
    fig.subplots_adjust(
        left=0.55 / w, right=1 - 0.1 / w, bottom=0.45 / h, top=1 - 0.5 / h, wspace=0.1, hspace=0.3
    )
    return fig


def illustrated_problems(analysis: Analysis, n: int = 3) -> tuple[int, ...]:
    """Problems worth drawing: the best, the median and the worst fitted (first experiment's best
    variant by CV log-likelihood, by absolute residual; ties broken by problem id)."""
    best = analysis.best_cv(next(iter(analysis.experiments)))
    residual = np.abs(best.predicted - best.observed)
    order = sorted(range(len(best.problems)), key=lambda j: (residual[j], best.problems[j]))
    if len(order) <= n:
        picks = order
    else:
        picks = [order[round(k * (len(order) - 1) / (n - 1))] for k in range(n)]
    return tuple(best.problems[j] for j in picks)


def cheapest_plan(run: ModelRun, variant: str, problem: int) -> tuple[PlanOutcome, float] | None:
    """The variant's lowest-cost surviving plan of a problem (first in the planner's order on
    ties), as its outcome, with its cost; None if no plan survived."""
    v = run.variant(variant)
    outcomes = run.outcomes[problem][v.plan_set, v.execution]
    alive = [(float(v.cost(o)), i, o) for i, o in enumerate(outcomes) if o.survived]
    if not alive:
        return None
    cost, _, outcome = min(alive, key=lambda t: t[:2])
    return outcome, cost


def plan_drawings(
    run: ModelRun, analysis: Analysis, problem_set: ProblemSet, n: int = 3
) -> dict[int, tuple[str, Callable[[], Figure]]]:
    """Keyframe drawings (the geometric solver's motion) of the cheapest plan of the best variant
    by CV log-likelihood for :func:`illustrated_problems`; problem id -> (caption, a function
    that draws the figure, where it is rendered: see :func:`~cogmodel.report.render_figures`)."""
    first = next(iter(analysis.experiments))
    best = analysis.best_cv(first)
    out: dict[int, tuple[str, Callable[[], Figure]]] = {}
    for pid in illustrated_problems(analysis, n):
        found = cheapest_plan(run, best.variant, pid)
        if found is None:
            continue
        outcome, cost = found
        problem = problem_set.problem(pid)
        j = best.problems.index(pid)
        hands = "one hand" if outcome.plan.one_hand else "two hands"
        mirror = ", hands swapped: the cheaper assignment" if outcome.mirrored else ""
        caption = (
            f"Problem {pid}: cheapest plan of `{best.variant}` ({hands}, cost {cost:g}{mirror}); "
            f"{first} data {best.observed[j]:.3f}, fitted P(one hand) {best.predicted[j]:.3f}"
        )
        motion = run.executed_motion(problem, outcome, run.variant(best.variant).execution)
        out[pid] = (caption, partial(plan_figure, motion, problem))
    return out
