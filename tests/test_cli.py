"""The main-job commands write their reports and the CLI's error contract holds."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

import cogmodel
from cogmodel.cli import build_parser, main

REPO = Path(__file__).resolve().parents[1]


def test_stability_table_written_for_every_configuration(tmp_path: Path, capsys) -> None:
    assert main(["stability", "--out", str(tmp_path)]) == 0
    rows = [
        line
        for line in (tmp_path / "stability.md").read_text().splitlines()
        if line.startswith("| ") and "configuration" not in line
    ]
    assert len(rows) == 35
    assert all(line.count("stable") == 2 and "UNSTABLE" not in line for line in rows)
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left behind


def test_user_error_is_one_line_without_traceback(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("format = 1\n[blocks.R]\ncolour = 'red'\n")
    assert main(["stability", "--problems", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cogmodel: error:") and str(bad) in err
    assert "Traceback" not in err and len(err.splitlines()) == 1


def test_help_lists_the_commands(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for command in ("problems", "stability", "gallery"):
        assert command in out


def test_help_imports_no_stage(tmp_path: Path) -> None:
    """`cogmodel --help` reads the commands' summaries without importing them or numpy (the
    stages take seconds to import; the help should take a fraction of one)."""
    code = (
        "import sys\n"
        "from cogmodel.cli import main\n"
        "try:\n"
        "    main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = [m for m in sys.modules if m.startswith('cogmodel.commands') or m == 'numpy']\n"
        "print('HEAVY', heavy)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    )
    assert "reproduce" in done.stdout and "HEAVY []" in done.stdout


def test_version(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"cogmodel {cogmodel.__version__}"


@pytest.mark.parametrize("command", ["plans", "reproduce", "predict", "stability"])
def test_every_default_is_in_the_help(command: str, capsys) -> None:
    parser = build_parser(command)
    with pytest.raises(SystemExit):
        parser.parse_args([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for action in sub.choices[command]._actions:
        unset = any(action.default is d for d in (None, False, argparse.SUPPRESS))
        if not unset and action.option_strings:
            option = action.option_strings[-1]
            after = text.split(option, 2)[-1]  # the option's entry (after the usage line)
            assert "default" in after.split(" --")[0], option


def test_own_problems_without_out_do_not_touch_reports(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "mine.toml"
    bad.write_text((REPO / "problems" / "paper.toml").read_text())
    before = sorted((REPO / "reports").rglob("*"))
    assert main(["gallery", "--problems", str(bad)]) == 2
    assert "--out: required" in capsys.readouterr().err
    assert sorted((REPO / "reports").rglob("*")) == before
