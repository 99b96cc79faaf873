"""The error promise of the command line, one case per class of mistake and per kind of file.

Every user mistake (a file, an option, the environment) is one line ``cogmodel: error: ...``
naming the file, field or option, exit status 2, and is found before anything is computed (the
cache folder is still absent afterwards). Real files, folders and commands throughout.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from cogmodel.cli import main

#: Two blocks, two configurations, one problem: the cheapest real run (symbolic variant).
PROBLEMS = """\
format = 1
[table]
friction = {friction}
[blocks.A]
colour = "red"
mass = {mass}
[blocks.C]
colour = "blue"
size = [{height}, 0.05, 0.05]
[[configurations]]
id = "start"
poses.A = {{ x = 0.0, z = 0.05 }}
poses.C = {{ x = 0.0, z = {top} }}
[[configurations]]
id = "end"
poses.A = {{ x = 0.125, z = 0.05 }}
poses.C = {{ x = -0.125, z = {half} }}
[[problems]]
id = {pid}
initial = "start"
target = "{target}"
"""
GOOD = {"friction": 0.5, "mass": 0.05, "height": 0.10, "pid": 1, "target": "end"}
DATA = "problem,experiment,kind,value,n\n{pid},lab,binomial,0.5,{n}\n"
UNWRITABLE = Path("/sys/cogmodel-test")  # read-only even for root


def problem_file(folder: Path, **changes: object) -> Path:
    values = {**GOOD, **changes}
    height = float(values["height"])  # type: ignore[arg-type]
    path = folder / "mine.toml"
    path.write_text(PROBLEMS.format(**values, top=0.10 + height / 2, half=height / 2))
    return path


def data_file(folder: Path, pid: object = 1, n: object = 10) -> Path:
    path = folder / "mine.csv"
    path.write_text(DATA.format(pid=pid, n=n))
    return path


def predict(folder: Path, *extra: str, problems: Path | None = None) -> list[str]:
    """A cheap `cogmodel predict` with its own cache and output folders under ``folder``."""
    problems = problems or problem_file(folder)
    args = ["predict", "--problems", str(problems), "--variants", "symbolic-efficient"]
    args += ["--jobs", "1", "--quiet"]
    if "--cache-dir" not in extra:
        args += ["--cache-dir", str(folder / "cache")]
    if "--out" not in extra:
        args += ["--out", str(folder / "out")]
    return args + list(extra)


def reproduce(folder: Path, *extra: str, out: bool = True) -> list[str]:
    args = ["reproduce", "--problems", str(problem_file(folder))]
    args += ["--data", str(data_file(folder)), "--variants", "symbolic-efficient", "--quiet"]
    args += ["--cache-dir", str(folder / "cache"), "--samples", "50", "--jobs", "1"]
    return args + (["--out", str(folder / "out")] if out else []) + list(extra)


def _fifo(folder: Path) -> Path:
    path = folder / "pipe.toml"
    os.mkfifo(path)
    return path


def _dir_entry(folder: Path) -> list[str]:
    """A warm cache, then one of its entries replaced by a folder."""
    assert main(predict(folder)) == 0
    entry = sorted((folder / "cache").rglob("*.pkl"))[0]
    entry.unlink()
    entry.mkdir()
    return predict(folder, "--out", str(folder / "out2"))


def _foreign_out(folder: Path) -> list[str]:
    (folder / "out").mkdir()
    (folder / "out" / "thesis.tex").write_text("my own file")
    return predict(folder)


def _out_is_a_file(folder: Path) -> list[str]:
    (folder / "out").write_text("")
    return predict(folder)


Case = Callable[[Path], list[str]]
#: (kind of file or class of mistake, what the command line is, text the one line must hold)
CASES: list[tuple[str, Case, str]] = [
    # problem files
    ("problems: a folder", lambda d: predict(d, problems=d), "not a regular file"),
    ("problems: a device", lambda d: predict(d, problems=Path("/dev/null")), "not a regular"),
    ("problems: a FIFO", lambda d: predict(d, problems=_fifo(d)), "not a regular file"),
    (
        "problems: id past int64",
        lambda d: predict(d, problems=problem_file(d, pid=2**63)),
        "problems[0].id: a problem id must be between 1 and 2**63 - 1",
    ),
    ("problems: id 0", lambda d: predict(d, problems=problem_file(d, pid=0)), "problems[0].id"),
    ("problems: size 1e300", lambda d: predict(d, problems=problem_file(d, height=1e300)), "size"),
    ("problems: mass 1e308", lambda d: predict(d, problems=problem_file(d, mass=1e308)), "mass"),
    ("problems: friction", lambda d: predict(d, problems=problem_file(d, friction=50)), "fricti"),
    (
        "problems: initial = target",
        lambda d: predict(d, problems=problem_file(d, target="start")),
        "nothing to re-arrange",
    ),
    # data files
    ("data: a folder", lambda d: [*reproduce(d), "--data", str(d)], "not a regular file"),
    (
        "data: id past int64",
        lambda d: [*reproduce(d), "--data", str(data_file(d, pid=2**63))],
        "column problem",
    ),
    (
        "data: n huge",
        lambda d: [*reproduce(d), "--data", str(data_file(d, n=10**30))],
        "column n",
    ),
    # the cache
    ("cache: unwritable", lambda d: predict(d, "--cache-dir", str(UNWRITABLE)), "--cache-dir"),
    ("cache: entry is a folder", _dir_entry, "cache entry cannot be read"),
    (
        "cache: inside --out",
        lambda d: predict(d, "--cache-dir", str(d / "out" / "c")),
        "--cache-dir",
    ),
    # outputs
    ("out: unwritable", lambda d: predict(d, "--out", str(UNWRITABLE)), "--out"),
    ("out: a file", _out_is_a_file, "not a folder"),
    ("out: a foreign folder", _foreign_out, "thesis.tex"),
    ("out: own inputs, no --out", lambda d: reproduce(d, out=False), "--out: required"),
    # options
    ("option: --max-extra-moves -1", lambda d: ["plans", "4", "--max-extra-moves", "-1"], "extra"),
    ("option: --jobs 0", lambda d: predict(d, "--jobs", "0"), "--jobs"),
    ("option: --beta nan", lambda d: predict(d, "--beta", "nan"), "--beta"),
    ("option: --seed -1", lambda d: reproduce(d, "--seed", "-1"), "--seed"),
    ("option: --samples 0", lambda d: reproduce(d, "--samples", "0"), "--samples"),
    ("option: --seconds 0", lambda d: ["plans", "4", "--seconds", "0"], "--seconds"),
    ("option: --problem 999", lambda d: predict(d, "--problem", "999"), "--problem"),
]


@pytest.mark.parametrize(("name", "case", "message"), CASES, ids=[c[0] for c in CASES])
def test_every_mistake_is_one_line_exit_2_before_computing(
    tmp_path: Path, capsys: pytest.CaptureFixture, name: str, case: Case, message: str
) -> None:
    argv = case(tmp_path)
    capsys.readouterr()
    cache_before = sorted((tmp_path / "cache").rglob("*")) if (tmp_path / "cache").exists() else []
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's option errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert re.match(r"cogmodel( \w+)?: error: ", lines[0]), lines[0]
    assert message in lines[0], lines[0]
    # found before anything was computed: the cache is as it was (absent for most cases)
    after = sorted((tmp_path / "cache").rglob("*")) if (tmp_path / "cache").exists() else []
    assert after == cache_before


def test_the_papers_files_still_load(capsys: pytest.CaptureFixture) -> None:
    """The bounds and the empty-problem rule leave the paper's 34 problems alone."""
    assert main(["problems"]) == 0
    assert capsys.readouterr().out.count("problem ") == 34


UNSTABLE = """\
format = 1
[blocks.A]
colour = "red"
[blocks.C]
colour = "blue"
[[configurations]]
id = "overhang"
poses.A = { x = 0.0, z = 0.05 }
poses.C = { x = 0.045, z = 0.15 }
[[configurations]]
id = "apart"
poses.A = { x = 0.125, z = 0.05 }
poses.C = { x = -0.125, z = 0.05 }
[[problems]]
id = 1
initial = "overhang"
target = "apart"
"""


def test_an_unstable_initial_scene_is_a_warning_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    path = tmp_path / "unstable.toml"
    path.write_text(UNSTABLE)
    assert main(predict(tmp_path, problems=path)) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "'overhang' (initial of problem 1) is unstable" in err
    assert "'apart'" not in err
