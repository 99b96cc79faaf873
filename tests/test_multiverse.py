"""The specification curve: its grid, its part swaps, and `cogmodel multiverse --quick`."""

from __future__ import annotations

import itertools
from collections import Counter

import pandas as pd
import pytest
from test_reproduce import PROBLEMS, participant_data

from cogmodel import multiverse as mv
from cogmodel.cli import main
from cogmodel.errors import CogmodelError
from cogmodel.variants import DART, FULL_EFFICIENT, NO_PHYSICS, PYMUNK, SYMBOLIC, MeanRule


@pytest.fixture
def experiment(tmp_path):
    """The tiny generated experiment of test_reproduce (6 problems, a lab and an online one)."""
    problems = tmp_path / "tiny.toml"
    problems.write_text(PROBLEMS)
    data = tmp_path / "tiny.csv"
    participant_data().to_csv(data, index=False)
    return problems, data, tmp_path


def test_the_grid_is_every_meaningful_combination_exactly_once():
    specs = mv.grid()
    assert len(specs) == len(set(specs))
    keys = Counter(tuple(getattr(s, n) for n in mv.CHOICES) for s in specs)
    assert max(keys.values()) == 1
    n_product = 1
    for options in mv.CHOICES.values():
        n_product *= len(options)
    # the only meaningless combinations: a threshold other than the default without physics
    without_physics = n_product // len(mv.CHOICES["physics"])
    dropped = without_physics - without_physics // len(mv.CHOICES["threshold"])
    assert mv.excluded() == dropped == 96
    assert len(specs) == n_product - dropped == 480
    for values in itertools.product(*mv.CHOICES.values()):
        spec = mv.Specification(*values)
        expected = spec.physics != "none" or spec.threshold == 0.1
        assert (spec in set(specs)) == expected, spec
    labels = [s.label for s in specs]
    assert len(set(labels)) == len(labels)  # labels name the variants: they must not collide
    assert mv.PAPER in set(specs)


def test_only_and_bad_options():
    part = mv.grid({"fix_rule": ["final"], "max_extra_moves": [0, 2]})
    assert len(part) == 480 // 2 // 3 * 2
    assert {s.max_extra_moves for s in part} == {0, 2}
    with pytest.raises(CogmodelError, match="max_extra_moves"):
        mv.Specification(max_extra_moves=3)
    with pytest.raises(CogmodelError, match="unknown choice"):
        mv.grid({"engine": ["dart"]})


def test_a_specification_swaps_the_parts_of_the_paper_variants():
    spec = mv.Specification(
        fix_rule="relative", max_extra_moves=0, choice_rule="mean", physics="pymunk", threshold=0.2
    )
    full = spec.variant(FULL_EFFICIENT)
    assert full.physics.engine is PYMUNK and full.physics.stability.threshold == 0.2
    assert full.plan_set.fix_rule == "relative" and full.plan_set.max_extra_moves == 0
    assert full.plan_set.which == "efficient" and full.cost == FULL_EFFICIENT.cost
    assert full.choice == MeanRule()
    symbolic = spec.variant(SYMBOLIC)
    assert symbolic.physics == NO_PHYSICS  # the symbolic variants take no physics
    # hence equal across physics and thresholds: predicted and fitted once
    assert symbolic == mv.Specification(
        fix_rule="relative", max_extra_moves=0, choice_rule="mean", physics="dart"
    ).variant(SYMBOLIC)
    assert mv.Specification(physics="none").variant(FULL_EFFICIENT).physics == NO_PHYSICS
    assert mv.PAPER.variant(FULL_EFFICIENT).physics.engine is DART
    noisy = mv.Specification(physics="dart-noisy", threshold=0.05).variant(FULL_EFFICIENT).physics
    assert noisy.engine is DART and noisy.perception is not None
    assert noisy.stability.threshold == 0.05
    assert mv.Specification(temperature="fitted", lapse_rate="fitted").free == ("beta", "lapse")
    assert mv.PAPER.free == ()


def test_experiment_roles():
    assert mv.experiment_roles(["mental", "physical"]) == {1: "physical", 2: "mental"}
    assert mv.experiment_roles(["lab", "online"]) == {1: "lab", 2: "online"}
    assert mv.experiment_roles(["lab"]) == {1: "lab"}


def test_quick_multiverse_end_to_end(experiment, monkeypatch):
    problems, data, tmp = experiment
    out = tmp / "out"
    args = ["multiverse", "--problems", str(problems), "--data", str(data), "--out", str(out)]
    args += ["--cache-dir", str(tmp / "cache"), "--samples", "100", "--quick", "--no-progress"]
    assert main(args) == 0
    table = pd.read_csv(out / "specifications.csv", keep_default_na=False)
    assert list(table.columns) == list(mv.CSV_COLUMNS)
    n_specs = len(mv.QUICK)
    assert len(table) == n_specs * 4 * 2  # specification x paper variant x experiment
    assert set(table["experiment"]) == {"lab", "online"}
    # with nothing fitted (beta = 1, no lapse) the cross-validated r is the r
    paper = table[(table["temperature"] == "fixed") & (table["lapse_rate"] == "none")]
    assert (paper["cv_r"] == paper["r"]).all() and (paper["beta"] == 1.0).all()
    claims = table[table["claim"] != ""]
    assert len(claims) == n_specs * len(mv.CLAIMS)
    assert set(claims["variant"]) == {c.b for c in mv.CLAIMS}
    p = claims["p"].astype(float)
    assert p.dropna().between(0, 1).all()
    # no test (NaN) only where the two variants predict alike (or r is undefined)
    assert claims.loc[p.isna(), "difference"].astype(float).fillna(0).abs().max() < 1e-12
    report = (out / "specifications.md").read_text()
    for claim in mv.CLAIMS:
        assert f"{claim.name} (`{'online' if claim.role == 2 else 'lab'}`): holds in " in report
    assert f"of {n_specs} specifications" in report
    assert all(f"`{s.label}`" in report for s in mv.QUICK)  # every specification reported
    assert "## By choice" in report and "| `physics` = dart |" in report
    assert (out / "fig_specifications.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a second run reads every fit from the cache (fitting would fail) and writes the same table
    csv = (out / "specifications.csv").read_bytes()
    with monkeypatch.context() as m:
        m.setattr(mv, "fit", lambda *a, **k: pytest.fail("fitted again"))
        assert main(args) == 0
    assert (out / "specifications.csv").read_bytes() == csv
    # the folder is shared as reports/ is: a reproduce into it keeps the multiverse's files
    again = ["reproduce", "--problems", str(problems), "--data", str(data), "--out", str(out)]
    again += ["--cache-dir", str(tmp / "cache"), "--samples", "100", "--no-progress"]
    assert main([*again, "--variants", "symbolic-efficient", "--jobs", "1"]) == 0
    assert (out / "report.md").exists() and (out / "specifications.csv").exists()
    # ... and its summary says how the claims fared across the specifications
    summary = (out / "report.md").read_text().split("## Summary", 1)[1].split("\n## ", 1)[0]
    assert "Robustness across the open modelling choices" in summary
    assert f"{len(mv.QUICK)} of the {len(mv.grid())} specifications" in summary
    claim = mv.CLAIMS[0]
    assert f"{claim.name} (`{'online' if claim.role == 2 else 'lab'}`): holds in " in summary
    # a curve computed from other data is named stale, not reported as this data's
    changed = tmp / "changed.csv"
    pd.read_csv(data).iloc[:-1].to_csv(changed, index=False)  # one observation fewer
    again[again.index(str(data))] = str(changed)
    assert main([*again, "--variants", "symbolic-efficient", "--jobs", "1"]) == 0
    summary = (out / "report.md").read_text().split("## Summary", 1)[1]
    assert "computed from other problems, data or code than this report" in summary


@pytest.mark.parametrize(
    ("only", "message"),
    [("engine=dart", "CHOICE one of"), ("max_extra_moves=two", "must be int"), ("physics=ode", "")],
)
def test_a_bad_only_is_one_line_before_computing(experiment, capsys, only, message):
    problems, data, tmp = experiment
    args = ["multiverse", "--problems", str(problems), "--data", str(data)]
    args += ["--out", str(tmp / "out"), "--cache-dir", str(tmp / "cache"), "--only", only]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cogmodel: error: --only") and message in err and "\n" not in err
    assert not (tmp / "out").exists() and not (tmp / "cache").exists()


def test_the_by_choice_counts_split_each_claim_by_the_options_the_run_varied():
    a = mv.Specification(physics="dart", threshold=0.05)
    b = mv.Specification(physics="dart", threshold=0.1)
    none = mv.Specification(physics="none")
    claim = mv.CLAIMS[0]

    def result(spec, difference, identical=False):
        return mv.ClaimResult(claim, "online", spec, difference, difference, 0.5, identical)

    claims = (result(a, 0.1), result(b, -0.1), result(none, 0.0, identical=True))
    run = mv.Multiverse((a, b, none), {}, claims, None, 10, 0, {})
    rows = {(name, option): cells[claim.name] for name, option, cells in run.by_choice()}
    # only the choices the run varied; a threshold is counted only where physics reads it
    assert rows == {
        ("physics", "none"): (0, 1, 1),
        ("physics", "dart"): (1, 2, 0),
        ("threshold", 0.05): (1, 1, 0),
        ("threshold", 0.1): (0, 1, 0),
    }
    table = "\n".join(mv._by_choice_table(run))
    assert "| `physics` = none | 0 of 1 (1) |" in table
    assert "| `threshold` = 0.05 | 1 of 1 |" in table


def test_a_difference_of_rounding_is_no_claim_either_way():
    """Where both fits reach beta = 0 at one lapse, full-efficient's r and the other's differ by
    about 1e-16, of either sign across CPUs: the two count as alike, never as holding."""
    spec = mv.Specification(physics="none")
    claim = mv.CLAIMS[0]
    for d in (2.2e-16, -1.1e-16):
        tie = mv.ClaimResult(claim, "online", spec, d, d, 0.13)
        assert tie.alike and not tie.holds
    assert mv.ClaimResult(claim, "online", spec, 1e-3, 1e-3, 0.3).holds
