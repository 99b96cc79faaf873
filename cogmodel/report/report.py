"""The generated report: ``report.md`` with its tables, their CSV twins, and the figures.

Every number comes from an :class:`~cogmodel.fitting.Analysis`; nothing is typed in. Output is
deterministic (fixed float formats, no timestamps, PNGs without software metadata) and every file
is written atomically through :mod:`cogmodel.fileio`, so a crash never leaves a half-written
report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from cogmodel.fileio import atomic_write, save_figure
from cogmodel.fitting import EPS, Analysis
from cogmodel.fitting.fit import BETA_GRID, BETA_MAX
from cogmodel.model.variants import Variant, describe_part
from cogmodel.report.figures import problem_bars, scatter_grid

#: Float format of every CSV the report writes.
CSV_FLOAT = "%.6f"
#: File names inside the output folder.
REPORT = "report.md"
FITS_CSV = "fits.csv"
COMPARISONS_CSV = "comparisons.csv"
HUMAN_CSV = "human_agreement.csv"
FITTED_CSV = "fitted.csv"
PROBLEMS_PNG = "fig_problems.png"
SCATTER_PNG = "fig_scatter.png"
PLAN_PNG = "fig_plan_{problem}.png"


def write_frame(path: Path, df: pd.DataFrame) -> Path:
    """Write a report table as CSV (floats as :data:`CSV_FLOAT`), atomically."""
    return atomic_write(path, df.to_csv(index=False, float_format=CSV_FLOAT, lineterminator="\n"))


def fmt(x: float, digits: int = 3) -> str:
    """A fixed-format number for the markdown; NaN (undefined) as n/a."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return f"{x:.{digits}f}"


def fmt_p(p: float, n_samples: int) -> str:
    """A bootstrap p-value; 0 of n samples is reported as < 1/n."""
    if math.isnan(p):
        return "n/a"
    return f"< {1.0 / n_samples:.4g}" if p == 0 else f"{p:.4f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def comparison_markdown(analysis: Analysis) -> str:
    """The paper's comparison table: variants x experiments with r, CI, CV r, beta and AIC."""
    exps = list(analysis.experiments)
    best = {e: analysis.best(e).variant for e in exps}
    header = ["variant"]
    for e in exps:
        header += [f"{e}: r [95% CI]", f"{e}: CV r", f"{e}: beta", f"{e}: AIC"]
    rows = []
    for v in analysis.variants:
        row = [v]
        for e in exps:
            f = analysis.fits[v, e]
            lo, hi = analysis.boot[v, e].ci()
            aic = fmt(f.aic, 1)
            row += [
                f"{fmt(f.r)} [{fmt(lo)}, {fmt(hi)}]",
                fmt(analysis.cv[v, e].r),
                fmt(f.beta),
                f"**{aic}**" if best[e] == v else aic,
            ]
        rows.append(row)
    return markdown_table(header, rows)


def tests_markdown(analysis: Analysis) -> str:
    """The paired comparisons with the difference in r, its CI and the bootstrap p."""
    rows = [
        [
            c.experiment,
            c.variant_a,
            c.variant_b,
            fmt(c.r_diff),
            f"[{fmt(c.ci_low)}, {fmt(c.ci_high)}]",
            fmt_p(c.p_value, analysis.n_samples),
        ]
        for c in analysis.comparisons
    ]
    header = ["experiment", "variant a", "variant b", "r(a) - r(b)", "95% CI", "p"]
    return markdown_table(header, rows)


#: fits.csv columns that state how a fit was made: the report says them once, in prose.
_RECORD_COLUMNS = ("likelihood", "n_problems", "free", "fixed", "bounds", "optimizer")


def _fits_table(table: pd.DataFrame) -> str:
    cols = [c for c in table.columns if c not in _RECORD_COLUMNS]
    digits = {"loglik": 2, "aic": 2, "bic": 2}
    rows = [
        [str(r[c]) if isinstance(r[c], str) else fmt(float(r[c]), digits.get(c, 3)) for c in cols]
        for _, r in table.iterrows()
    ]
    return markdown_table(cols, rows)


def _per_problem_tables(analysis: Analysis) -> str:
    parts = []
    for e, obs in analysis.experiments.items():
        variants = list(analysis.variants)
        header = ["problem", "data", "n", *variants]
        rows = []
        for j, problem in enumerate(obs.problems):
            preds = [fmt(analysis.fits[v, e].predicted[j]) for v in variants]
            rows.append([str(problem), fmt(obs.value[j]), str(int(obs.n[j])), *preds])
        parts.append(f"### {e}\n\n" + markdown_table(header, rows))
    return "\n\n".join(parts)


def _human_section(analysis: Analysis) -> str:
    lines = []
    for e, obs in analysis.experiments.items():
        what = "share of people who used one hand" if obs.kind == "binomial" else "mean rating"
        lines.append(
            f"- `{e}`: {obs.n_problems} problems, {what}, n = {int(obs.n.min())}"
            + (f"-{int(obs.n.max())}" if obs.n.max() != obs.n.min() else "")
            + " per problem"
            + (
                "; participants resampled in the bootstrap"
                if e in analysis.participants_resampled
                else ""
            )
            + "."
        )
    for h in analysis.human:
        lines.append(
            f"- Agreement of `{h.experiment_a}` and `{h.experiment_b}` over {h.n_problems} "
            f"problems: r = {fmt(h.r)}, 95% CI [{fmt(h.ci_low)}, {fmt(h.ci_high)}]."
        )
    return "\n".join(lines)


def _fit_records(analysis: Analysis) -> str:
    """How the fits were made: free and fixed parameters with their bounds, the start grid and
    the optimizer, each stated once for the fits that share it."""
    groups: dict[tuple[str, ...], list[str]] = {}
    for (v, e), f in analysis.fits.items():
        free = ", ".join(
            f"{n} in [{lo:g}, {hi:g}] ({f.units.get(n, '')})".replace(" ()", "")
            for n, (lo, hi) in f.bounds.items()
        )
        fixed = ", ".join(f"{n} = {x:g}" for n, x in f.fixed.items()) or "none"
        key = (free, fixed, f.grid, f.optimizer)
        groups.setdefault(key, []).append(f"`{v}`/`{e}`")
    lines = []
    for (free, fixed, grid, optimizer), fits in groups.items():
        which = "all fits" if len(groups) == 1 else ", ".join(fits)
        lines.append(
            f"- {which}: free {free}; fixed {fixed}; start grid {grid}; optimizer {optimizer}."
        )
    return "\n".join(lines)


def _variants_section(variants: Sequence[Variant]) -> str:
    """Each variant's parts with every parameter and setting, as it was run (before fitting):
    a table of the parts that tell variants apart, and the stability settings and body stated
    once when every variant shares them."""
    shared = {
        "stability": {v.physics.stability for v in variants},
        "body": {v.body for v in variants},
    }
    header = ["variant", "plan set", "physics", "cost", "choice"]
    header += [k for k, values in shared.items() if len(values) > 1]
    rows = []
    for v in variants:
        row = [
            f"`{v.name}`",
            f"`{describe_part(v.plan_set)}`",
            f"`{v.physics.name}`",
            f"`{describe_part(v.cost)}`",
            f"`{describe_part(v.choice)}`",
        ]
        if len(shared["stability"]) > 1:
            row.append(f"`{describe_part(v.physics.stability)}`")
        if len(shared["body"]) > 1:
            row.append(f"`{describe_part(v.body)}`")
        rows.append(row)
    lines = [markdown_table(header, rows)]
    if len(shared["stability"]) == 1:
        lines.append(
            f"Stability check of every variant with physics: `{variants[0].physics.stability}`."
        )
    if len(shared["body"]) == 1:
        lines.append(f"Body of every variant that computes motion: `{variants[0].body}`.")
    return "\n\n".join(lines)


def _methods(analysis: Analysis) -> str:
    nan_samples = {
        key: int(np.isnan(b.r).sum()) for key, b in analysis.boot.items() if np.isnan(b.r).any()
    }
    likelihoods = sorted({(f.experiment, f.likelihood) for f in analysis.fits.values()})
    text = [
        "- Choice: P(one hand) is the variant's choice rule over the costs of its surviving "
        "solutions, with temperature beta fitted by maximum likelihood per variant and "
        f"experiment (beta in [0, {BETA_MAX:g}]; a fit at {BETA_MAX:g} means the data favour "
        "choosing the cheapest plan almost always).",
        "- Likelihoods: "
        + "; ".join(f"`{e}`: {name}" for e, name in likelihoods)
        + ". binomial = value x n of n people (fractional counts kept); beta = mean rating "
        "~ Beta(p phi, (1 - p) phi), phi fitted, means squeezed by (y (n - 1) + 0.5) / n; "
        "lsq = Normal(p, sigma), sigma fitted. Nuisance parameters count in AIC and BIC "
        f"(BIC's n = number of problems). Predictions are clipped to [{EPS:g}, 1 - {EPS:g}].",
        "- Fit: grid start, fine-grid refinement, then statsmodels GenericLikelihoodModel with "
        "scipy L-BFGS-B (bounded); SEs from the numerical Hessian, n/a at a bound.",
        "- CV: leave one problem out; the held-out problem is predicted from a fit to the others.",
        f"- Bootstrap: {analysis.n_samples} resamples of problems with replacement"
        + (
            " (and of participants within "
            + ", ".join(f"`{e}`" for e in analysis.participants_resampled)
            + ")"
            if analysis.participants_resampled
            else ""
        )
        + " "
        f"(numpy default_rng, seed {analysis.seed}), shared by all variants, so comparisons are "
        f"paired; beta refitted in every resample on a grid of {BETA_GRID.size} values "
        "(relative step about 7%); r weighted by how often a problem was drawn; 95% percentile "
        "intervals. p = share of resamples in which variant a's r is not above variant b's.",
    ]
    if nan_samples:
        text.append(
            "- Resamples in which r was undefined (constant predictions) and left out of the "
            "intervals: " + ", ".join(f"{v}/{e}: {n}" for (v, e), n in nan_samples.items()) + "."
        )
    return "\n".join(text)


def write_report(
    analysis: Analysis,
    out_dir: Path | str,
    *,
    title: str = "Model comparison",
    provenance: Mapping[str, str] | None = None,
    notes: Sequence[str] = (),
    plan_figures: Mapping[int, tuple[str, Figure]] | None = None,
    extra_files: Mapping[str, str] | None = None,
    variants: Sequence[Variant] = (),
) -> list[Path]:
    """Write report.md, its CSV twins and figures into ``out_dir``; return the paths written.

    ``provenance`` lines (e.g. the command, the problem and data files) head the report;
    ``notes`` are listed as found by the run (e.g. unsolved problems); ``plan_figures`` maps a
    problem id to a caption and a drawing of a plan; ``extra_files`` maps files written by the
    caller (such as predictions.csv) to a description for the file list; ``variants`` (the
    run's) are described part by part.
    """
    out = Path(out_dir)
    written = [
        write_frame(out / FITS_CSV, analysis.fits_table()),
        write_frame(out / COMPARISONS_CSV, analysis.comparisons_table()),
        write_frame(out / HUMAN_CSV, analysis.human_table()),
        write_frame(out / FITTED_CSV, analysis.predictions_table()),
        save_figure(problem_bars(analysis), out / PROBLEMS_PNG),
        save_figure(scatter_grid(analysis), out / SCATTER_PNG),
    ]
    plans = dict(plan_figures or {})
    for pid, (_, fig) in plans.items():
        written.append(save_figure(fig, out / PLAN_PNG.format(problem=pid)))
    files = {
        FITS_CSV: "one row per variant and experiment",
        COMPARISONS_CSV: "paired bootstrap comparisons",
        HUMAN_CSV: "agreement between experiments",
        FITTED_CSV: "per-problem data, fitted and cross-validated predictions",
        **(extra_files or {}),
    }
    sections = [
        f"# {title}\n\nGenerated by cogmodel; do not edit by hand (re-run to update)."
        + ("\n\n" + "\n".join(f"- {k}: {v}" for k, v in provenance.items()) if provenance else ""),
        "## Data\n\n" + _human_section(analysis),
        "## Model comparison\n\nr = Pearson correlation of the fitted predictions with the data "
        "(95% bootstrap CI); CV r = leave-one-problem-out; bold = lowest AIC per experiment.\n\n"
        + comparison_markdown(analysis),
        "## Paired comparisons\n\n" + tests_markdown(analysis)
        if analysis.comparisons
        else "## Paired comparisons\n\nNo pair of compared variants was run.",
        f"## Figures\n\n![Per-problem data and the best variant]({PROBLEMS_PNG})\n\n"
        f"![Data against each variant]({SCATTER_PNG})"
        + "".join(
            f"\n\n{caption}:\n\n![Plan of problem {pid}]({PLAN_PNG.format(problem=pid)})"
            for pid, (caption, _) in plans.items()
        ),
        "## All fits\n\n" + _fits_table(analysis.fits_table()),
        "## How the fits were made\n\n"
        + _fit_records(analysis)
        + "\n\nIntervals of beta (`beta_ci_low`, `beta_ci_high`) are profile-likelihood "
        "intervals (likelihood ratio, chi2(1) at 95%; at a bound one-sided, cut at the 50:50 "
        "chi-bar-square value 2.71, Self & Liang 1987).",
        *(
            [
                "## Variants\n\nEvery part of every variant with all its parameters and "
                "settings, as run (the fitted values are in the tables above):\n\n"
                + _variants_section(variants)
            ]
            if variants
            else []
        ),
        "## Per-problem predictions (fitted beta)\n\n" + _per_problem_tables(analysis),
    ]
    if notes:
        sections.append("## Notes from the run\n\n" + "\n".join(f"- {n}" for n in notes))
    sections.append("## Methods\n\n" + _methods(analysis))
    sections.append("## Files\n\n" + "\n".join(f"- `{k}`: {v}" for k, v in files.items()))
    written.append(atomic_write(out / REPORT, "\n\n".join(sections) + "\n"))
    return written
