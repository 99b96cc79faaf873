"""The main-job commands write their reports and the CLI's error contract holds."""

from __future__ import annotations

from pathlib import Path

import pytest

from cogmodel.cli import main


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
