"""predict: variants share work, results are cached, CSVs are written, Dask gives the same."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from cogmodel.cli import main
from cogmodel.errors import CogmodelError
from cogmodel.model.predict import run_model
from cogmodel.report.tables import SOLUTION_COLUMNS, write_run_tables
from cogmodel.scene import ProblemSet, load_problems
from cogmodel.symbolic.search import solve
from cogmodel.variants import SYMBOLIC_EFFICIENT, FullCost, MeanRule, PlanSet, predict

# Problems whose efficient plan sets are small: the planner alone answers in well under a second.
SMALL = (2, 4, 5, 7, 8, 34)


@pytest.fixture(scope="module")
def problems() -> list:
    ps: ProblemSet = load_problems()
    return [ps.problem(i) for i in SMALL]


VARIANTS = [
    SYMBOLIC_EFFICIENT,
    SYMBOLIC_EFFICIENT.swap("symbolic-efficient-f", cost=FullCost()),
    SYMBOLIC_EFFICIENT.swap("symbolic-efficient-mean", choice=MeanRule()),
]


def test_symbolic_predictions_match_the_plans(problems: list, tmp_path: Path) -> None:
    preds = predict(problems, VARIANTS, cache_dir=tmp_path)
    assert list(preds) == [v.name for v in VARIANTS]
    vp = preds["symbolic-efficient"]
    assert vp.problems == SMALL
    for p, sol in zip(problems, vp.solutions, strict=True):
        plans = solve(p, "efficient").plans
        assert sol.one_hand == tuple(q.one_hand for q in plans)
        assert sol.cost == tuple(float(q.makespan) for q in plans)
        s = np.array(sol.cost)
        one = np.array(sol.one_hand)
        expected = np.exp(-s[one]).sum() / np.exp(-s).sum()
        assert vp.p_one(1.0)[0, SMALL.index(p.id)] == pytest.approx(expected)
    f = preds["symbolic-efficient-f"].solutions
    for p, sol in zip(problems, f, strict=True):
        plans = solve(p, "efficient").plans
        assert sol.cost == tuple(q.makespan + 0.5 * q.multi_block_moves for q in plans)


def test_warm_run_reads_the_cache_and_agrees(problems: list, tmp_path: Path) -> None:
    cold = run_model(problems, VARIANTS, cache_dir=tmp_path)
    entries = sorted(tmp_path.rglob("*.pkl"))
    assert entries
    mtimes = [e.stat().st_mtime_ns for e in entries]
    warm = run_model(problems, VARIANTS, cache_dir=tmp_path)
    assert sorted(tmp_path.rglob("*.pkl")) == entries
    assert [e.stat().st_mtime_ns for e in entries] == mtimes  # nothing recomputed
    for name in cold.predictions:
        assert cold.predictions[name].solutions == warm.predictions[name].solutions
    # a corrupt entry is recomputed, and the answer does not change
    entries[0].write_bytes(entries[0].read_bytes()[:-5])
    again = run_model(problems, VARIANTS, cache_dir=tmp_path)
    for name in cold.predictions:
        assert cold.predictions[name].solutions == again.predictions[name].solutions


def test_csv_files(problems: list, tmp_path: Path) -> None:
    run = run_model(problems, VARIANTS, cache_dir=tmp_path / "c")
    pred, sol = write_run_tables(run, tmp_path, {v.name: [1, 2] for v in VARIANTS})
    with sol.open() as f:
        rows = list(csv.DictReader(f))
    n_plans = sum(len(solve(p, "efficient").plans) for p in problems)
    assert len(rows) == n_plans * len(VARIANTS)
    assert set(rows[0]) == set(SOLUTION_COLUMNS)
    assert {r["stable"] for r in rows} == {""}  # no physics in these variants
    with pred.open() as f:
        prows = list(csv.DictReader(f))
    assert len(prows) == len(SMALL) * len(VARIANTS) * 2
    r = next(r for r in prows if r["problem"] == "7" and r["beta"] == "1")
    assert int(r["n_one_hand"]) + int(r["n_two_hand"]) == len(solve(problems[3], "efficient").plans)
    assert not list(tmp_path.glob(".*.tmp"))


def test_cli_writes_reports(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    code = main(
        [
            "predict",
            "--variants",
            "symbolic-efficient",
            "--problem",
            "2",
            "--problem",
            "7",
            "--beta",
            "1",
            "--beta",
            "3",
            "--jobs",
            "1",
            "--cache-dir",
            str(tmp_path / "c"),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    assert code == 0
    assert "symbolic-efficient" in capsys.readouterr().out
    with (tmp_path / "out" / "predictions.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["problem"], r["beta"]) for r in rows] == [
        ("2", "1"),
        ("2", "3"),
        ("7", "1"),
        ("7", "3"),
    ]
    assert main(["predict", "--problem", "999", "--out", str(tmp_path)]) == 2
    assert "no problem(s) [999]" in capsys.readouterr().err


def test_bad_requests(problems: list, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    with pytest.raises(CogmodelError):
        run_model(problems, [SYMBOLIC_EFFICIENT, SYMBOLIC_EFFICIENT])
    with pytest.raises(CogmodelError):
        run_model([], [SYMBOLIC_EFFICIENT])
    monkeypatch.setattr("cogmodel.model.predict.DASK_CONNECT_TIMEOUT", "1s")
    # An empty cache, so that there is work to send (cached results need no scheduler).
    with pytest.raises(CogmodelError, match="Dask scheduler"):
        run_model(
            problems[:1], [SYMBOLIC_EFFICIENT], cache_dir=tmp_path, scheduler="tcp://127.0.0.1:1"
        )


def test_dask_local_cluster_gives_the_same(problems: list, tmp_path: Path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    local = run_model(problems, VARIANTS, cache_dir=tmp_path / "a")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = run_model(
            problems, VARIANTS, cache_dir=tmp_path / "b", scheduler=cluster.scheduler_address
        )
    for name in local.predictions:
        assert local.predictions[name].solutions == remote.predictions[name].solutions
    assert list((tmp_path / "b").rglob("*.pkl"))  # the worker wrote the shared cache


def test_planner_parameters_are_part_of_the_plan_set(problems: list, tmp_path: Path) -> None:
    relative = PlanSet("efficient", fix_rule="relative")
    assert relative != SYMBOLIC_EFFICIENT.plan_set
    variant = SYMBOLIC_EFFICIENT.swap("symbolic-efficient-relative", plan_set=relative)
    preds = predict(problems, [SYMBOLIC_EFFICIENT, variant], cache_dir=tmp_path)
    for p, sol in zip(problems, preds[variant.name].solutions, strict=True):
        plans = solve(p, "efficient", fix_rule="relative").plans
        assert sol.cost == tuple(float(q.makespan) for q in plans)


@pytest.mark.parametrize("n_jobs", [1, 2])
def test_progress_counts_the_problems_not_in_the_cache(
    problems: list, tmp_path: Path, n_jobs: int
) -> None:
    calls: list[tuple[int, int]] = []
    first = run_model(
        problems[:3],
        [SYMBOLIC_EFFICIENT],
        cache_dir=tmp_path,
        n_jobs=n_jobs,
        progress=lambda done, total: calls.append((done, total)),
    )
    assert calls == [(0, 3), (1, 3), (2, 3), (3, 3)]
    calls.clear()
    again = run_model(
        problems[:4], [SYMBOLIC_EFFICIENT], cache_dir=tmp_path, progress=lambda *a: calls.append(a)
    )
    assert calls == [(0, 1), (1, 1)]  # three come from the cache
    assert again.predictions["symbolic-efficient"].problems == (*first.problems, SMALL[3])
