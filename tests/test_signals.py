"""SIGTERM and SIGINT stop ``cogmodel predict`` and every process it started.

A real cold run on the paper's hardest problems (so the joblib workers are busy in DART and the
solver when the signal arrives), in a subprocess; psutil (installed with dask, a test extra)
lists its children.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_leaves_no_process_behind(tmp_path: Path, signum: int, code: int) -> None:
    cmd = [sys.executable, "-m", "cogmodel", "predict", "--variants", "full"]
    cmd += ["--problem", "30", "--problem", "31", "--jobs", "2", "--quiet"]
    cmd += ["--cache-dir", str(tmp_path / "cache"), "--out", str(tmp_path / "out")]
    # A shell without job control starts background commands with SIGINT ignored, and a child
    # inherits that (Python then installs no KeyboardInterrupt handler): the test suite run in
    # the background, as CI may, would test an interrupt the user has asked to ignore.
    run = subprocess.Popen(
        cmd, cwd=REPO, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint
    )
    parent = psutil.Process(run.pid)
    deadline = time.monotonic() + 120
    workers: list[psutil.Process] = []
    while len(workers) < 2 and run.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
        children = parent.children(recursive=True)
        workers = [p for p in children if "loky" in " ".join(p.cmdline())]
    assert run.poll() is None and len(workers) >= 2, "the workers never started"
    time.sleep(2)  # let them get busy computing
    children = parent.children(recursive=True)
    run.send_signal(signum)
    assert run.wait(timeout=30) == code
    assert run.stderr is not None and "Traceback" not in run.stderr.read()
    _, alive = psutil.wait_procs(children, timeout=5)
    alive = [p for p in alive if _running(p)]
    for p in alive:  # do not leave them to the next test either
        p.kill()
    assert not alive, [" ".join(p.cmdline())[:80] for p in alive]
    assert not (tmp_path / "out").exists()


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _running(p: psutil.Process) -> bool:
    try:
        return p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False
