"""The fits run with one BLAS thread, and the counts are restored afterwards."""

from __future__ import annotations

import pytest
import scipy.optimize  # noqa: F401  (loads scipy's own OpenBLAS beside numpy's)
from threadpoolctl import threadpool_info

from cogmodel.fitting.blas import one_blas_thread


def _blas_threads() -> list[int]:
    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def test_one_thread_inside_and_the_counts_restored_after() -> None:
    before = _blas_threads()

    @one_blas_thread()
    def fit() -> list[int]:
        return _blas_threads()

    assert fit() == [1] * len(before)
    with one_blas_thread():
        assert _blas_threads() == [1] * len(before)
    assert _blas_threads() == before


def test_the_counts_are_restored_when_the_block_raises() -> None:
    before = _blas_threads()
    with pytest.raises(ValueError), one_blas_thread():
        raise ValueError("a failed fit")
    assert _blas_threads() == before
