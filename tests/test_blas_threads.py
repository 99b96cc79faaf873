"""The fits run with one OpenBLAS thread, and the counts are restored afterwards."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize  # noqa: F401  (loads scipy's own OpenBLAS beside numpy's)

from cogmodel.fitting.blas import _loaded_openblas, one_blas_thread


def test_one_thread_inside_and_the_counts_restored_after() -> None:
    libs = _loaded_openblas()
    if not libs:
        pytest.skip("no OpenBLAS loaded (another BLAS): one_blas_thread does nothing")
    before = [get() for get, _ in libs]
    with one_blas_thread():
        assert [get() for get, _ in libs] == [1] * len(libs)
        a = np.arange(12.0).reshape(3, 4)
        np.testing.assert_array_equal(a @ a.T, np.einsum("ij,kj->ik", a, a))
    assert [get() for get, _ in libs] == before


def test_the_counts_are_restored_when_the_block_raises() -> None:
    libs = _loaded_openblas()
    before = [get() for get, _ in libs]
    with pytest.raises(ValueError), one_blas_thread():
        raise ValueError("a failed fit")
    assert [get() for get, _ in libs] == before
