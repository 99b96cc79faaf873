"""`cogmodel reproduce` end to end on a small generated experiment, and its input checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cogmodel.cli import main
from cogmodel.fitting import COMPARISON_COLUMNS, FIT_COLUMNS

PROBLEMS = """
format = 1
name = "tiny"
description = "two-block moves between stacks of three upright blocks"

[table]
spots = [-0.0791, 0.0000, 0.0791]
x_min = -0.30
x_max = 0.30
friction = 0.5

[blocks.R]
colour = "red"
size = [0.10, 0.05, 0.05]
mass = 0.05

[blocks.Y]
colour = "yellow"
size = [0.10, 0.05, 0.05]
mass = 0.05

[blocks.B]
colour = "blue"
size = [0.10, 0.05, 0.05]
mass = 0.05

[[configurations]]
id = 0
poses.R = { x = -0.0791, z = 0.0500, angle_deg = 0.0 }
poses.Y = { x = 0.0000, z = 0.0500, angle_deg = 0.0 }
poses.B = { x = 0.0791, z = 0.0500, angle_deg = 0.0 }

[[configurations]]
id = 1
poses.R = { x = 0.0000, z = 0.1500, angle_deg = 0.0 }
poses.Y = { x = 0.0000, z = 0.0500, angle_deg = 0.0 }
poses.B = { x = 0.0791, z = 0.0500, angle_deg = 0.0 }

[[configurations]]
id = 2
poses.R = { x = -0.0791, z = 0.0500, angle_deg = 0.0 }
poses.Y = { x = 0.0000, z = 0.0500, angle_deg = 0.0 }
poses.B = { x = 0.0000, z = 0.1500, angle_deg = 0.0 }

[[configurations]]
id = 3
poses.R = { x = 0.0000, z = 0.1500, angle_deg = 0.0 }
poses.Y = { x = 0.0000, z = 0.0500, angle_deg = 0.0 }
poses.B = { x = 0.0000, z = 0.2500, angle_deg = 0.0 }

[[configurations]]
id = 4
poses.R = { x = 0.0000, z = 0.1500, angle_deg = 0.0 }
poses.Y = { x = 0.0000, z = 0.0500, angle_deg = 0.0 }
poses.B = { x = -0.0791, z = 0.0500, angle_deg = 0.0 }

[[problems]]
id = 1
initial = 1
target = 2

[[problems]]
id = 2
initial = 2
target = 1

[[problems]]
id = 3
initial = 0
target = 3

[[problems]]
id = 4
initial = 3
target = 0

[[problems]]
id = 5
initial = 0
target = 4

[[problems]]
id = 6
initial = 4
target = 0
"""

#: The variant without geometry whose solution sets stay small (the full set runs to thousands).
VARIANTS = ["symbolic-efficient"]


def participant_data() -> pd.DataFrame:
    """A lab experiment (0/1 per person) and an online one (ratings), one row per response."""
    rng = np.random.default_rng(0)
    share = {1: 0.8, 2: 0.3, 3: 0.6, 4: 0.2, 5: 0.5, 6: 0.9}
    rows = []
    for person in range(6):
        for problem, p in share.items():
            rows.append((f"L{person}", problem, "lab", "binomial", int(rng.random() < p)))
    for person in range(5):
        for problem, p in share.items():
            rating = float(np.clip(p + rng.normal(0, 0.15), 0, 1))
            rows.append((f"W{person}", problem, "online", "rating", round(rating, 3)))
    return pd.DataFrame(rows, columns=["participant", "problem", "experiment", "kind", "response"])


@pytest.fixture
def experiment(tmp_path):
    problems = tmp_path / "tiny.toml"
    problems.write_text(PROBLEMS)
    data = tmp_path / "tiny.csv"
    participant_data().to_csv(data, index=False)
    return problems, data, tmp_path


def reproduce(problems, data, out, cache, *extra: str) -> int:
    return main(
        [
            "reproduce",
            "--problems",
            str(problems),
            "--data",
            str(data),
            "--out",
            str(out),
            "--cache-dir",
            str(cache),
            "--samples",
            "200",
            "--variants",
            *VARIANTS,
            "--no-progress",
            "--jobs",
            "1",
            *extra,
        ]
    )


def test_new_experiment_end_to_end(experiment):
    problems, data, tmp = experiment
    out_a, out_b = tmp / "a", tmp / "b"
    assert reproduce(problems, data, out_a, tmp / "cache", "--seed", "3") == 0
    fits = pd.read_csv(out_a / "fits.csv")
    assert list(fits.columns) == list(FIT_COLUMNS)
    assert sorted(zip(fits["variant"], fits["experiment"], strict=True)) == sorted(
        (v, e) for v in VARIANTS for e in ("lab", "online")
    )
    assert set(fits["likelihood"]) == {"binomial", "beta"}
    assert (fits["n_problems"] == 6).all()
    comparisons = pd.read_csv(out_a / "comparisons.csv")
    assert list(comparisons.columns) == list(COMPARISON_COLUMNS)
    assert {"r_diff", "p_two_sided", "p_one_sided", "identical"} <= set(comparisons.columns)
    predictions = pd.read_csv(out_a / "predictions.csv")
    assert set(predictions["variant"]) == set(VARIANTS)
    assert set(predictions["problem"]) == {1, 2, 3, 4, 5, 6}
    report = (out_a / "report.md").read_text()
    assert "participants resampled" in report
    for _, row in fits.iterrows():  # the report prints the run's numbers
        assert f"{row['r']:.3f} [{row['r_ci_low']:.3f}, {row['r_ci_high']:.3f}]" in report
    for name in ("fig_problems.png", "fig_scatter.png"):
        assert (out_a / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    plans = sorted(p.name for p in out_a.glob("fig_plan_*.png"))
    assert len(plans) == 3 and all(f"]({name})" in report for name in plans)
    # same seed: the same bytes (predictions now come from the cache)
    assert reproduce(problems, data, out_b, tmp / "cache", "--seed", "3") == 0
    for path in sorted(out_a.iterdir()):
        assert path.read_bytes() == (out_b / path.name).read_bytes(), path.name


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.assign(problem=d["problem"].replace(4, 9)), "problem(s) [9]"),
        (lambda d: d.drop(columns=["kind"]), "missing column(s) kind"),
        (lambda d: d.assign(response=d["response"] * 3), "outside [0, 1]"),
    ],
)
def test_bad_data_is_a_clear_error_before_computing(experiment, capsys, mutate, message):
    problems, data, tmp = experiment
    bad = tmp / "bad.csv"
    mutate(pd.read_csv(data)).to_csv(bad, index=False)
    code = reproduce(problems, bad, tmp / "out", tmp / "cache")
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and str(bad) in err
    assert "Traceback" not in err
    assert not (tmp / "out").exists()  # nothing computed, nothing written
    assert not (tmp / "cache").exists()


CUSTOM = """
from cogmodel.variants import SYMBOLIC_EFFICIENT, MeanRule

VARIANTS = [SYMBOLIC_EFFICIENT.swap("symbolic-efficient-mean", choice=MeanRule())]
"""


def test_a_variant_file_gets_the_whole_report_beside_the_presets(experiment):
    problems, data, tmp = experiment
    variants = tmp / "mine.py"
    variants.write_text(CUSTOM)
    out = tmp / "custom"
    assert reproduce(problems, data, out, tmp / "cache", "--variant-file", str(variants)) == 0
    fits = pd.read_csv(out / "fits.csv")
    assert set(fits["variant"]) == {"symbolic-efficient", "symbolic-efficient-mean"}
    solutions = pd.read_csv(out / "solutions.csv")
    assert "symbolic-efficient-mean" in set(solutions["variant"])
    report = (out / "report.md").read_text()
    assert "symbolic-efficient-mean" in report and "--variant-file" in report


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("VARIANTS = [", "SyntaxError"),
        ("import nothing_here\nVARIANTS = []", "ModuleNotFoundError at line 1"),
        ("X = 1", "defines no VARIANTS"),
        ("VARIANTS = []", "non-empty list"),
        ("VARIANTS = ['full']", "VARIANTS[0] is a str"),
        (
            "from cogmodel.variants import FULL\nVARIANTS = [FULL, FULL.swap('full')]",
            "names full more than once",
        ),
        (
            "from cogmodel.variants import FULL, MeanRule\n"
            "VARIANTS = [FULL.swap('full', choice=MeanRule())]",
            "has the name of a preset",
        ),
    ],
)
def test_a_bad_variant_file_is_one_line_naming_it(experiment, capsys, text, message):
    problems, data, tmp = experiment
    variants = tmp / "bad.py"
    variants.write_text(text)
    code = reproduce(problems, data, tmp / "out", tmp / "cache", "--variant-file", str(variants))
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and str(variants) in err and "\n" not in err
    assert not (tmp / "out").exists()  # checked before anything is computed


def test_the_example_variant_file_reports_its_custom_rule(experiment):
    """analyses/example_variants.py (a cheapest-plan rule with a fitted lapse, on the full
    model's DART physics) through the whole report of a small experiment."""
    problems, data, tmp = experiment
    example = Path(__file__).resolve().parents[1] / "analyses" / "example_variants.py"
    out = tmp / "example"
    assert reproduce(problems, data, out, tmp / "cache", "--variant-file", str(example)) == 0
    fits = pd.read_csv(out / "fits.csv")
    custom = fits[fits["variant"] == "full-efficient-cheapest"]
    assert len(custom) == 2 and custom["free"].str.contains("lapse").all()
    assert "CheapestRule(lapse=0.05, beta=1.0)" in (out / "report.md").read_text()


def test_the_report_opens_with_the_protocol_and_flags_small_data(experiment, capsys):
    """Issue 16 on the tiny experiment: the new sections and columns, the small-data warning
    (6 problems, below the minimum) in the summary and on stderr, and --no-lapse."""
    problems, data, tmp = experiment
    assert reproduce(problems, data, tmp / "a", tmp / "cache") == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: small data:") and "6 problems" in err[0]
    report = (tmp / "a" / "report.md").read_text()
    heads = ["## Summary", "## Paper protocol", "## Model comparison (cross-validated)"]
    assert [report.index(h) for h in heads] == sorted(report.index(h) for h in heads)
    assert "**Small data:**" in report and "## Fits without a lapse" in report
    fits = pd.read_csv(tmp / "a" / "fits.csv")
    assert fits["lapse"].between(0, 1).all() and fits["free"].str.contains("lapse").all()
    for column in ("loglik_no_lapse", "aic_no_lapse", "cv_loglik_no_lapse", "lapse_ci_high"):
        assert fits[column].notna().all(), column
    assert (fits["aic_no_lapse"] >= fits["aic"] - 2.0 - 1e-6).all()  # one parameter more at most
    ceilings = pd.read_csv(tmp / "a" / "noise_ceilings.csv")
    assert set(ceilings["method"]) == {"split-half"}  # the tiny data has one row per person
    protocol = pd.read_csv(tmp / "a" / "paper_protocol.csv")
    assert list(protocol["variant"]) == ["symbolic-efficient"] * 2
    assert reproduce(problems, data, tmp / "b", tmp / "cache", "--no-lapse") == 0
    plain = pd.read_csv(tmp / "b" / "fits.csv")
    assert plain["lapse"].isna().all() and plain["loglik_no_lapse"].isna().all()
    assert "--no-lapse" in (tmp / "b" / "report.md").read_text()
