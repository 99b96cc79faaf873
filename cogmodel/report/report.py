"""The generated report: ``report.md`` with its tables, their CSV twins, and the figures.

Every number comes from an :class:`~cogmodel.fitting.Analysis`; nothing is typed in. Output is
deterministic (fixed float formats, no timestamps, PNGs without software metadata) and every file
is written atomically through :mod:`cogmodel.fileio`, so a crash never leaves a half-written
report.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from cogmodel.fileio import atomic_write, figure_png
from cogmodel.fitting import EPS, Analysis
from cogmodel.fitting.analysis import MAX_UNDEFINED_SHARE, MIN_PROBLEMS
from cogmodel.fitting.bootstrap import TEST_METHOD
from cogmodel.fitting.protocol import PAPER_HUMAN_R, PAPER_SOURCE, PaperProtocol
from cogmodel.fitting.spec import BETA_GRID, BETA_MAX, LAPSE_GRID, LAPSE_MAX
from cogmodel.model.variants import Variant, describe_part
from cogmodel.processes import in_processes
from cogmodel.report.figures import problem_bars, scatter_grid

#: Float format of every CSV the report writes.
CSV_FLOAT = "%.6f"
#: File names inside the output folder.
REPORT = "report.md"
FITS_CSV = "fits.csv"
COMPARISONS_CSV = "comparisons.csv"
HUMAN_CSV = "human_agreement.csv"
FITTED_CSV = "fitted.csv"
PROTOCOL_CSV = "paper_protocol.csv"
PROTOCOL_TESTS_CSV = "paper_tests.csv"
CEILINGS_CSV = "noise_ceilings.csv"
#: The summary's sentence on the claims' robustness when no specification curve is at hand.
NO_ROBUSTNESS = (
    "Robustness of the paper's claims across modelling choices: no specification curve in "
    "this folder (run `cogmodel multiverse` into it, or `make multiverse`)."
)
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


def _ceiling_note(analysis: Analysis, e: str) -> str:
    c = analysis.ceilings.get(e)
    if c is None:
        return ""
    return f" (ceiling {'>= ' if c.lower_bound else ''}{fmt(c.r, 2)})"


def _interval(f, name: str) -> str:
    lo, hi = f.intervals.get(name, (float("nan"), float("nan")))
    return f"[{fmt(lo)}, {fmt(hi)}]"


def comparison_markdown(analysis: Analysis) -> str:
    """The model comparison: variants x experiments with the cross-validated log-likelihood
    (primary; bold = best), CV r, r with its bootstrap CI, the fitted beta and lapse with their
    profile intervals, and AIC (secondary)."""
    exps = list(analysis.experiments)
    best = {e: analysis.best_cv(e).variant for e in exps}
    header = ["variant"]
    for e in exps:
        header += [
            f"{e}: CV log-lik",
            f"{e}: CV r",
            f"{e}: r [95% CI]{_ceiling_note(analysis, e)}",
            f"{e}: beta [profile CI]",
        ]
        if analysis.lapse:
            header.append(f"{e}: lapse [profile CI]")
        header.append(f"{e}: AIC")
    rows = []
    for v in analysis.variants:
        row = [v]
        for e in exps:
            f = analysis.fits[v, e]
            lo, hi = analysis.boot[v, e].ci()
            cv = fmt(analysis.cv[v, e].loglik, 1)
            row += [
                f"**{cv}**" if best[e] == v else cv,
                fmt(analysis.cv[v, e].r),
                f"{fmt(f.r)} [{fmt(lo)}, {fmt(hi)}]",
                f"{fmt(f.beta)} {_interval(f, 'beta')}",
            ]
            if analysis.lapse:
                row.append(f"{fmt(f.lapse)} {_interval(f, 'lapse')}")
            row.append(fmt(f.aic, 1))
        rows.append(row)
    return markdown_table(header, rows)


def no_lapse_markdown(analysis: Analysis) -> str:
    """The same fits with the lapse fixed at 0 (the fits before issue 16)."""
    exps = list(analysis.experiments)
    header = ["variant"]
    for e in exps:
        header += [f"{e}: beta", f"{e}: log-lik", f"{e}: AIC", f"{e}: CV log-lik", f"{e}: CV r"]
    rows = []
    for v in analysis.variants:
        row = [v]
        for e in exps:
            f, cv = analysis.no_lapse[v, e], analysis.cv_no_lapse[v, e]
            row += [fmt(f.beta), fmt(f.loglik, 1), fmt(f.aic, 1), fmt(cv.loglik, 1), fmt(cv.r)]
        rows.append(row)
    return markdown_table(header, rows)


def _p_cells(test, n_samples: int) -> list[str]:
    if test.identical:
        return ["identical predictions", "n/a", "n/a"]
    return [
        fmt_p(test.p_two_sided, n_samples),
        fmt_p(test.p_one_sided, n_samples),
        fmt_p(test.p_percentile_one_sided, n_samples),
    ]


P_HEADER = ["p two-sided", "p one-sided (a > b)", "percentile p (a > b)"]
TEST_HEADER = ["experiment", "variant a", "variant b", "r(a) - r(b)", "95% CI"]


def protocol_markdown(protocol: PaperProtocol, analysis: Analysis) -> str:
    """The paper's protocol: r per paper variant and experiment beside the paper's value and the
    noise ceiling, and the paper's comparisons as bootstrap tests."""
    exps = list(analysis.experiments)
    header = ["variant"]
    for e in exps:
        header += [f"{e}: r [95% CI]{_ceiling_note(analysis, e)}", f"{e}: paper r"]
    rows = []
    for v in dict.fromkeys(r.variant for r in protocol.rows):
        row = [v]
        for e in exps:
            x = protocol.row(v, e)
            row += [f"{fmt(x.r)} [{fmt(x.ci_low)}, {fmt(x.ci_high)}]", fmt(x.paper_r, 2)]
        rows.append(row)
    ceilings = "; ".join(
        f"`{e}` {'>= ' if c.lower_bound else ''}{fmt(c.r)}" for e, c in protocol.ceilings.items()
    )
    human = [
        h for h in analysis.human if {h.experiment_a, h.experiment_b} == {"physical", "mental"}
    ]
    tests = [
        [
            t.claim.experiment,
            t.claim.variant_a,
            t.claim.variant_b,
            fmt(t.test.r_diff),
            f"[{fmt(t.test.ci_low)}, {fmt(t.test.ci_high)}]",
            *_p_cells(t.test, protocol.n_samples),
            t.claim.paper,
        ]
        for t in protocol.tests
    ]
    text = [
        "The paper's formula exactly: P(one hand) = sum over one-hand solutions of e^(-cost) / "
        "sum over all solutions of e^(-cost), cost = s (symbolic) or f (full), i.e. the sum rule "
        "at beta = 1 with no lapse; nothing is fitted. r = Pearson correlation with the data, "
        f"95% percentile interval over {protocol.n_samples} bootstrap resamples (seed "
        f"{protocol.seed}; "
        + (
            "participants resampled within problems in "
            + ", ".join(f"`{e}`" for e in protocol.participants_resampled)
            + ", problems resampled"
            if protocol.participants_resampled
            else "problems resampled: the data have no per-participant rows"
        )
        + f"). Paper r: the values the paper's text reports ({PAPER_SOURCE}); the paper's "
        "figure gives the others only as scatter plots. Noise ceiling (the highest r any model "
        f"could reach with these data): {ceilings}.",
        markdown_table(header, rows),
    ]
    if human:
        h = human[0]
        text.append(
            f"The two experiments' data correlate r = {fmt(h.r)} [{fmt(h.ci_low)}, "
            f"{fmt(h.ci_high)}] (paper: r = {PAPER_HUMAN_R:.2f})."
        )
    if tests:
        text.append(
            "The paper's comparisons, each as a test of whether variant a correlates better "
            f"than b: {TEST_METHOD}. The paper's one-sided direction is a > b in every row "
            '(its "comparisons to ... p < .05" and "r = .68 ... compared to r = 0.63").\n\n'
            + markdown_table(
                [*TEST_HEADER, *P_HEADER, "paper"],
                tests,
            )
        )
    return "\n\n".join(text)


def summary_markdown(analysis: Analysis, robustness: Sequence[str] = ()) -> str:
    """The headline: the paper protocol, the CV comparison, robustness, and warnings."""
    lines = []
    protocol = analysis.protocol
    if protocol is not None and protocol.rows:
        reported = [x for x in protocol.rows if not math.isnan(x.paper_r)]
        if reported:
            lines.append(
                "- Paper protocol (beta = 1, no lapse): "
                + "; ".join(
                    f"`{x.variant}` on `{x.experiment}` r = {fmt(x.r, 2)} (paper {x.paper_r:.2f})"
                    for x in reported
                )
                + "."
            )
        for t in protocol.tests:
            verdict = (
                "identical predictions"
                if t.test.identical
                else f"two-sided p = {fmt_p(t.test.p_two_sided, protocol.n_samples)}, "
                f"percentile p = {fmt_p(t.test.p_percentile_one_sided, protocol.n_samples)}"
            )
            lines.append(
                f"- `{t.claim.experiment}`: `{t.claim.variant_a}` - `{t.claim.variant_b}` "
                f"r difference {fmt(t.test.r_diff)} ({verdict}; paper {t.claim.paper})."
            )
    for e in analysis.experiments:
        b = analysis.best_cv(e)
        c = analysis.ceilings.get(e)
        lines.append(
            f"- Best by cross-validated log-likelihood on `{e}`"
            + (" (every fit with a lapse)" if analysis.lapse else "")
            + f": `{b.variant}` (CV log-lik {fmt(analysis.cv[b.variant, e].loglik, 1)}, "
            f"CV r {fmt(analysis.cv[b.variant, e].r)}; best by AIC `{analysis.best(e).variant}`)"
            + (
                f"; noise ceiling {'>= ' if c.lower_bound else ''}{fmt(c.r)} ({c.method})."
                if c
                else "."
            )
        )
    lines += [f"- {s}" for s in robustness or [NO_ROBUSTNESS]]
    lines += [f"- **Small data:** {w}." for w in analysis.warnings()]
    return "\n".join(lines)


def tests_markdown(analysis: Analysis) -> str:
    """The paired comparisons of fitted variants: the difference in r, its CI and the tests."""
    rows = [
        [
            c.experiment,
            c.variant_a,
            c.variant_b,
            fmt(c.r_diff),
            f"[{fmt(c.ci_low)}, {fmt(c.ci_high)}]",
            *_p_cells(c, analysis.n_samples),
        ]
        for c in analysis.comparisons
    ]
    return markdown_table([*TEST_HEADER, *P_HEADER], rows)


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
    lapse_grid = (
        f" and the lapse on {LAPSE_GRID.size} values in [0, {LAPSE_GRID[-1]:g}]"
        if analysis.lapse
        else ""
    )
    text = [
        "- Choice: P(one hand) is the variant's choice rule over the costs of its surviving "
        "solutions, with temperature beta fitted by maximum likelihood per variant and "
        f"experiment (beta in [0, {BETA_MAX:g}]; a fit at {BETA_MAX:g} means the data favour "
        "choosing the cheapest plan almost always)"
        + (
            f", and a lapse fitted in [0, {LAPSE_MAX:g}] (P = (1 - lapse) P_rule + lapse / 2). "
            "Why a lapse by default, an argument that does not look at the fit: a variant with no "
            "surviving one-hand (or two-hand) solution predicts exactly 0 (or 1), and its "
            f"likelihood is then set by the clipping constant {EPS:g}, not by the model. The fits "
            "with the lapse fixed at 0 are kept (`*_no_lapse` columns)."
            if analysis.lapse
            else "; no lapse unless the variant's rule has one (run without the default lapse)."
        ),
        "- Comparison: primary is the leave-one-problem-out cross-validated log-likelihood "
        "(sum over held-out problems of the log-likelihood under a fit to the others, nuisance "
        "parameter included; no penalty needed) with the CV r; AIC and BIC are secondary. "
        "Intervals of beta and the lapse are profile-likelihood intervals.",
        "- Noise ceiling per experiment: the expected r between the true per-problem values and "
        "data from this many people, sqrt(reliability). "
        + "; ".join(f"`{e}`: {c.method}, {c.description}" for e, c in analysis.ceilings.items())
        + ". A lower bound holds whatever the unknown spread of the single ratings.",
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
        f"(relative step about 7%){lapse_grid}; "
        "r weighted by how often a problem was drawn; 95% percentile intervals. "
        f"Tests: {TEST_METHOD}. Identical predictions are not tested.",
        f"- Small data: flagged below {MIN_PROBLEMS} problems per experiment or when r is "
        f"undefined in more than {MAX_UNDEFINED_SHARE:.0%} of the resamples.",
    ]
    if nan_samples:
        text.append(
            "- Resamples in which r was undefined (constant predictions) and left out of the "
            "intervals: " + ", ".join(f"{v}/{e}: {n}" for (v, e), n in nan_samples.items()) + "."
        )
    return "\n".join(text)


#: A figure, or a function that draws it (so that it is drawn where it is rendered).
Drawing = Figure | Callable[[], Figure]


def _png(figures: Mapping[str, Drawing], name: str) -> bytes:
    """The PNG of one of the report's figures."""
    fig = figures[name]
    return figure_png(fig if isinstance(fig, Figure) else fig())


def render_figures(
    analysis: Analysis, plan_figures: Mapping[int, tuple[str, Drawing]] | None, n_jobs: int = 1
) -> Iterator[tuple[str, bytes]]:
    """The report's figures as (file name, PNG bytes), in the order they are done, rendered in
    up to ``n_jobs`` processes (-1: one per core) from this call on: a caller can write other
    files meanwhile and pass this to :func:`write_report` (the figures take a second of CPU
    each, the scatter grid two; the same bytes in any process)."""
    figures = {  # the scatter grid first: it takes longest
        SCATTER_PNG: partial(scatter_grid, analysis),
        PROBLEMS_PNG: partial(problem_bars, analysis),
        **{PLAN_PNG.format(problem=pid): fig for pid, (_, fig) in (plan_figures or {}).items()},
    }
    return in_processes(_png, figures, list(figures), n_jobs)


def write_report(
    analysis: Analysis,
    out_dir: Path | str,
    *,
    title: str = "Model comparison",
    provenance: Mapping[str, str] | None = None,
    notes: Sequence[str] = (),
    plan_figures: Mapping[int, tuple[str, Drawing]] | None = None,
    extra_files: Mapping[str, str] | None = None,
    variants: Sequence[Variant] = (),
    robustness: Sequence[str] = (),
    n_jobs: int = 1,
    rendering: Iterable[tuple[str, bytes]] | None = None,
) -> list[Path]:
    """Write report.md, its CSV twins and figures into ``out_dir``; return the paths written.

    ``provenance`` lines (e.g. the command, the problem and data files) head the report;
    ``notes`` are listed as found by the run (e.g. unsolved problems); ``plan_figures`` maps a
    problem id to a caption and a drawing of a plan; ``extra_files`` maps files written by the
    caller (such as predictions.csv) to a description for the file list; ``variants`` (the
    run's) are described part by part; ``robustness`` sentences (from the specification curve,
    :func:`cogmodel.multiverse.robustness`) go into the summary. ``rendering``: the figures from
    :func:`render_figures` of the same ``analysis`` and ``plan_figures``, if the caller started
    them; else they are rendered here in up to ``n_jobs`` processes.
    """
    out = Path(out_dir)
    plans = dict(plan_figures or {})
    if rendering is None:  # rendered while the tables are written
        rendering = render_figures(analysis, plans, n_jobs)
    written = [
        write_frame(out / FITS_CSV, analysis.fits_table()),
        write_frame(out / COMPARISONS_CSV, analysis.comparisons_table()),
        write_frame(out / HUMAN_CSV, analysis.human_table()),
        write_frame(out / FITTED_CSV, analysis.predictions_table()),
        write_frame(out / CEILINGS_CSV, analysis.ceilings_table()),
    ]
    protocol = analysis.protocol
    if protocol is not None and protocol.rows:
        written.append(write_frame(out / PROTOCOL_CSV, protocol.table()))
        written.append(write_frame(out / PROTOCOL_TESTS_CSV, protocol.tests_table()))
    files = {
        FITS_CSV: "one row per variant and experiment",
        COMPARISONS_CSV: "paired bootstrap comparisons",
        HUMAN_CSV: "agreement between experiments",
        FITTED_CSV: "per-problem data, fitted and cross-validated predictions",
        CEILINGS_CSV: "noise ceiling per experiment and how it was estimated",
        **(
            {
                PROTOCOL_CSV: "the paper's protocol: r per paper variant and experiment",
                PROTOCOL_TESTS_CSV: "the paper's comparisons as bootstrap tests",
            }
            if protocol is not None and protocol.rows
            else {}
        ),
        **(extra_files or {}),
    }
    sections = [
        f"# {title}\n\nGenerated by cogmodel; do not edit by hand (re-run to update)."
        + ("\n\n" + "\n".join(f"- {k}: {v}" for k, v in provenance.items()) if provenance else ""),
        "## Summary\n\n" + summary_markdown(analysis, robustness),
        "## Paper protocol\n\n" + protocol_markdown(protocol, analysis)
        if protocol is not None and protocol.rows
        else "## Paper protocol\n\nNone of the paper's four variants was run.",
        "## Model comparison (cross-validated)\n\nCV log-lik = leave-one-problem-out "
        "log-likelihood, summed over the held-out problems (higher is better; bold = best per "
        "experiment); CV r = r of the held-out predictions; r = Pearson correlation of the "
        "fitted predictions with the data (95% bootstrap percentile CI), beside the "
        "experiment's noise ceiling; beta and lapse with 95% profile-likelihood intervals; AIC "
        "secondary.\n\n" + comparison_markdown(analysis),
        *(
            [
                "## Fits without a lapse\n\nThe same variants with the lapse fixed at 0 (a "
                f"prediction of exactly 0 or 1 is clipped to {EPS:g}, which then decides the "
                "likelihood):\n\n" + no_lapse_markdown(analysis)
            ]
            if analysis.no_lapse
            else []
        ),
        "## Data\n\n" + _human_section(analysis),
        "## Paired comparisons\n\nFitted variants, refitted in every resample; "
        + TEST_METHOD
        + ".\n\n"
        + tests_markdown(analysis)
        if analysis.comparisons
        else "## Paired comparisons\n\nNo pair of compared variants was run.",
        "## Figures\n\n"
        f"![Per-problem data, the paper's model and the best variant by CV]({PROBLEMS_PNG})\n\n"
        "Bars: the data per problem with 95% intervals (Wilson score intervals of a share of n "
        "people; a normal interval of a mean rating when the single ratings are known; none "
        "otherwise), beside the fitted predictions of the paper's model (`full-efficient`) and "
        "of the best variant by cross-validated log-likelihood.\n\n"
        f"![Data against each variant]({SCATTER_PNG})\n\n"
        "Scatter: data against each variant's fitted prediction, points labelled by problem; "
        "r with its 95% bootstrap percentile interval."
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
        "## Per-problem predictions (fitted)\n\n" + _per_problem_tables(analysis),
    ]
    if notes:
        sections.append("## Notes from the run\n\n" + "\n".join(f"- {n}" for n in notes))
    sections.append("## Methods\n\n" + _methods(analysis))
    sections.append("## Files\n\n" + "\n".join(f"- `{k}`: {v}" for k, v in files.items()))
    written += [atomic_write(out / name, png) for name, png in sorted(rendering)]
    written.append(atomic_write(out / REPORT, "\n\n".join(sections) + "\n"))
    return written
