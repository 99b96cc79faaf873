"""The effort and noisy variants' outputs do not move with the BLAS kernel nor a 1e-9 m shift.

Slow (several minutes of CPU per run, four cold runs): runs ``benchmarks/bench_blas.py``, which
runs the effort variant (issue 15) and ``full-efficient-noisy`` on problems 7, 18, 23 and 26
under the native OpenBLAS kernel, under ``OPENBLAS_CORETYPE=SandyBridge`` and ``Prescott``, and
with every scene moved by 1e-9 m, each in a subprocess on a fresh cache, and exits 1 unless
survival, mirrored, f, the recoverable falls and P(stable) are identical in every row and each
plan's effort is within 1 % of the native run's on at least 99 % of the plans and within 5 % on
all.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_blas.py"


@pytest.mark.slow
def test_effort_and_noisy_variants_do_not_move_with_the_blas_kernel_or_a_shift() -> None:
    done = subprocess.run(
        [sys.executable, str(BENCH), "--parallel", "2"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.rstrip().splitlines()[-1] == "reproducible within the bounds"
