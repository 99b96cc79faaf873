"""Report folders are whole: the old one or the new one, never a mix, whatever stops the run.

Real runs of ``cogmodel reproduce`` on a tiny experiment, killed with SIGKILL while the report is
being written, and run out of file space (RLIMIT_FSIZE, which the kernel enforces as a full
disk would be, for root too); plus the rules of :class:`cogmodel.fileio.OutputFolder` directly.
"""

from __future__ import annotations

import os
import resource
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_reproduce import PROBLEMS, participant_data

from cogmodel.errors import OutputError
from cogmodel.fileio import MANIFEST, OutputFolder, atomic_write

REPO = Path(__file__).resolve().parents[1]


def snapshot(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_a_command_replaces_only_its_own_files(tmp_path: Path) -> None:
    out = tmp_path / "reports"
    gallery, report = OutputFolder(out, "gallery"), OutputFolder(out, "reproduce")
    with gallery.replace() as staging:
        atomic_write(staging / "problems" / "p1.png", b"png")
    with report.replace() as staging:
        atomic_write(staging / "report.md", "seed 1")
        atomic_write(staging / "fig_plan_34.png", b"old figure")
    with report.replace() as staging:  # the next run draws another plan
        atomic_write(staging / "report.md", "seed 2")
        atomic_write(staging / "fig_plan_2.png", b"new figure")
    assert sorted(snapshot(out)) == [MANIFEST, "fig_plan_2.png", "problems/p1.png", "report.md"]
    assert report.written == ["fig_plan_2.png", "report.md"]
    assert (out / "report.md").read_text() == "seed 2"
    assert not [p for p in tmp_path.iterdir() if p.name != "reports"]  # no staging left


def test_an_error_while_writing_leaves_the_old_folder(tmp_path: Path) -> None:
    out = OutputFolder(tmp_path / "out", "reproduce")
    with out.replace() as staging:
        atomic_write(staging / "a.csv", "old")
        atomic_write(staging / "b.csv", "old")
    before = snapshot(out.path)
    with pytest.raises(KeyboardInterrupt), out.replace() as staging:
        atomic_write(staging / "a.csv", "new")
        raise KeyboardInterrupt  # Ctrl-C halfway through
    assert snapshot(out.path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_foreign_folders_are_refused_not_emptied(tmp_path: Path) -> None:
    (tmp_path / "thesis").mkdir()
    (tmp_path / "thesis" / "chapter1.tex").write_text("years of work")
    with pytest.raises(OutputError, match=r"chapter1\.tex"):
        OutputFolder(tmp_path / "thesis", "reproduce").check()
    out = OutputFolder(tmp_path / "out", "predict")
    with out.replace() as staging:
        atomic_write(staging / "predictions.csv", "p")
    with pytest.raises(OutputError, match="belongs to the output of `cogmodel predict`"):
        OutputFolder(tmp_path / "out", "reproduce").check(["predictions.csv"])
    (out.path / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"notes\.txt, which cogmodel did not write"):
        out.check()
    assert (tmp_path / "thesis" / "chapter1.tex").read_text() == "years of work"


def test_outputs_follow_the_umask(tmp_path: Path) -> None:
    """atomic_write's temporary file is 0600; the output must be what open() would create."""
    umask = os.umask(0o022)
    os.umask(umask)
    path = atomic_write(tmp_path / "x.csv", "a")
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    out = OutputFolder(tmp_path / "rep", "reproduce")
    with out.replace() as staging:
        atomic_write(staging / "r.md", "r")
    assert stat.S_IMODE(out.path.stat().st_mode) == 0o777 & ~umask
    assert stat.S_IMODE((out.path / "r.md").stat().st_mode) == 0o666 & ~umask


def test_staging_folders_of_killed_runs_are_removed(tmp_path: Path) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".out.cogmodel-new-{dead.pid}-x1"
    (stale / "half").mkdir(parents=True)
    mine = tmp_path / f".out.cogmodel-new-{os.getpid()}-x2"  # a live run's: kept
    mine.mkdir()
    with OutputFolder(tmp_path / "out", "reproduce").replace() as staging:
        atomic_write(staging / "r.md", "r")
    assert not stale.exists() and mine.exists()


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """The tiny experiment of test_reproduce, and its reports with seeds 1 and 2 (warm cache)."""
    tmp = tmp_path_factory.mktemp("tiny")
    problems, data = tmp / "tiny.toml", tmp / "tiny.csv"
    problems.write_text(PROBLEMS)
    participant_data().to_csv(data, index=False)
    for seed in (1, 2):
        cmd = reproduce_cmd(problems, data, tmp, tmp / f"seed{seed}", seed)
        subprocess.run(cmd, cwd=REPO, check=True)
    return problems, data, tmp


def reproduce_cmd(problems: Path, data: Path, tmp: Path, out: Path, seed: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "cogmodel",
        "reproduce",
        "--problems",
        str(problems),
        "--data",
        str(data),
        "--out",
        str(out),
        "--cache-dir",
        str(tmp / "cache"),
        "--variants",
        "symbolic-efficient",
        "--samples",
        "100",
        "--jobs",
        "1",
        "--seed",
        str(seed),
        "--quiet",
    ]


def test_a_kill_while_writing_leaves_the_old_report_or_the_new(tiny) -> None:
    problems, data, tmp = tiny
    old, new = snapshot(tmp / "seed1"), snapshot(tmp / "seed2")
    assert old != new and old.keys() == new.keys()
    out = tmp / "out"
    seen = set()
    for delay in (0.0, 0.3):
        shutil.rmtree(out, ignore_errors=True)
        shutil.copytree(tmp / "seed1", out)
        run = subprocess.Popen(reproduce_cmd(problems, data, tmp, out, 2), cwd=REPO)
        # wait for the staging folder: the report is being written into it
        while run.poll() is None and not list(tmp.glob(".out.cogmodel-new-*")):
            time.sleep(0.005)
        time.sleep(delay)
        run.send_signal(signal.SIGKILL)
        run.wait()
        now = snapshot(out)
        assert now in (old, new), sorted(k for k in now if now.get(k) != old.get(k))
        seen.add("old" if now == old else "new")
    assert "old" in seen  # at least one kill landed while the new report was half written


def _small_file_limit() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails (EFBIG)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))


def test_a_full_disk_is_one_line_and_leaves_the_old_report(tiny) -> None:
    problems, data, tmp = tiny
    out = tmp / "full"
    shutil.copytree(tmp / "seed1", out)
    assert max(len(b) for b in snapshot(out).values()) > 20_000  # a figure will not fit
    old = snapshot(out)
    done = subprocess.run(
        reproduce_cmd(problems, data, tmp, out, 2),
        cwd=REPO,
        capture_output=True,
        text=True,
        preexec_fn=_small_file_limit,
    )
    err = done.stderr.strip()
    assert done.returncode == 2 and len(err.splitlines()) == 1, err
    assert err.startswith("cogmodel: error: ") and "cannot write: File too large" in err
    assert snapshot(out) == old
    assert not list(tmp.glob(".full.*"))
