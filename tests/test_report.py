"""The generated report: numbers from the analysis, CSV twins, same bytes, no temp files."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from cogmodel.fitting import COMPARISON_COLUMNS, FIT_COLUMNS, Observations, analyse
from cogmodel.report.report import fmt_p, render_figures, write_report
from cogmodel.variants import SolutionCosts, SumRule, VariantPredictions

N = 12


def predictions(name: str, seed: int) -> VariantPredictions:
    rng = np.random.default_rng(seed)
    sols = []
    for i in range(1, N + 1):
        k = int(rng.integers(2, 6))
        one = [True, False] + [bool(x) for x in rng.integers(0, 2, k - 2)]
        cost = rng.integers(2, 8, k).astype(float)
        sols.append(SolutionCosts(i, tuple(one), tuple(cost)))
    return VariantPredictions(name, tuple(range(1, N + 1)), tuple(sols), SumRule())


@pytest.fixture(scope="module")
def analysis():
    truth = predictions("full-efficient", 1)
    p = truth.p_one(0.7)[0]
    rng = np.random.default_rng(2)
    rows = [(i + 1, "lab", "binomial", rng.binomial(10, p[i]) / 10, 10) for i in range(N)]
    rows += [(i + 1, "online", "rating", float(np.clip(p[i], 0.05, 0.95)), 40) for i in range(N)]
    data = pd.DataFrame(rows, columns=["problem", "experiment", "kind", "value", "n"])
    preds = {"full-efficient": truth, "full": predictions("full", 5)}
    return analyse(preds, data, n_samples=300, seed=1)


def test_report_files_tables_and_determinism(analysis, tmp_path):
    a = write_report(analysis, tmp_path / "a", provenance={"command": "`test`"}, notes=["a note"])
    b = write_report(analysis, tmp_path / "b", provenance={"command": "`test`"}, notes=["a note"])
    names = sorted(p.name for p in a)
    assert names == sorted(p.name for p in b)
    for pa in a:
        assert pa.read_bytes() == (tmp_path / "b" / pa.name).read_bytes(), pa.name
    assert not [p for p in (tmp_path / "a").iterdir() if p.name.startswith(".")]  # no temp files
    fits = pd.read_csv(tmp_path / "a" / "fits.csv")
    assert list(fits.columns) == list(FIT_COLUMNS)
    comps = pd.read_csv(tmp_path / "a" / "comparisons.csv")
    assert list(comps.columns) == list(COMPARISON_COLUMNS)
    assert len(comps) == 2  # full-efficient vs full, per experiment
    md = (tmp_path / "a" / "report.md").read_text()
    for _, row in fits.iterrows():
        assert f"| {row['variant']} | {row['experiment']} | {row['beta']:.3f} |" in md
    for _, row in comps.iterrows():
        assert f"| {row['r_diff']:.3f} | [{row['ci_low']:.3f}, {row['ci_high']:.3f}] |" in md
    assert "a note" in md and "`test`" in md
    assert "](fig_problems.png)" in md and "Wilson score intervals" in md
    # the headline first: summary, then the paper's protocol, then the CV comparison
    order = [md.index(h) for h in ("## Summary", "## Paper protocol", "## Model comparison (cr")]
    assert order == sorted(order)
    protocol = pd.read_csv(tmp_path / "a" / "paper_protocol.csv")
    assert set(protocol["variant"]) == {"full", "full-efficient"}
    tests = pd.read_csv(tmp_path / "a" / "paper_tests.csv")
    assert tests.empty  # the paper's claims name its experiments, physical and mental
    assert "**Small data:**" not in md  # 12 problems, r defined in every resample
    # per-problem table: the data beside each variant's fitted prediction
    lab = analysis.experiments["lab"]
    fe = analysis.fits["full-efficient", "lab"]
    assert f"| 1 | {lab.value[0]:.3f} | 10 | {fe.predicted[0]:.3f} |" in md
    fitted = pd.read_csv(tmp_path / "a" / "fitted.csv")
    assert len(fitted) == 2 * 2 * N


def test_figures_rendered_in_other_processes_are_the_same_files(analysis, tmp_path):
    """``render_figures`` started before the tables are written (in two processes, a figure
    given as a function drawn there) writes the bytes of the figures drawn here."""

    def drawing() -> Figure:
        fig = Figure(figsize=(2, 2))
        fig.add_subplot().plot([0, 1], [1, 0])
        return fig

    plans = {3: ("a plan", drawing)}
    here = write_report(analysis, tmp_path / "here", plan_figures=plans)
    rendering = render_figures(analysis, plans, n_jobs=2)
    there = write_report(analysis, tmp_path / "there", plan_figures=plans, rendering=rendering)
    assert sorted(p.name for p in here) == sorted(p.name for p in there)
    assert "fig_plan_3.png" in {p.name for p in here}
    for path in here:
        assert path.read_bytes() == (tmp_path / "there" / path.name).read_bytes(), path.name


def test_p_values_are_never_printed_as_zero():
    assert fmt_p(0.0, 10_000) == "< 0.0001"
    assert fmt_p(0.0312, 10_000) == "0.0312"


def test_observations_with_participants_get_error_bars():
    from cogmodel.report.figures import data_interval

    responses = np.array([[0.2, 0.9], [0.4, 0.7], [0.3, 0.8]])
    obs = Observations(
        "online", "rating", (1, 2), responses.mean(0), np.array([3.0, 3.0]), responses
    )
    err = data_interval(obs)
    assert err.shape == (2, 2) and np.all(err > 0)
    assert (
        data_interval(Observations("online", "rating", (1,), np.array([0.5]), np.ones(1))) is None
    )
