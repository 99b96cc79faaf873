"""One BLAS thread while fitting: the fits' linear algebra is tiny, and threads cost more.

The fitting calls BLAS and LAPACK thousands of times on vectors of a few dozen entries (scipy's
L-BFGS-B on one to three parameters, the likelihood's products). OpenBLAS starts its threads on
such calls anyway, and on the 2-core machine their waiting doubled the CPU time of the analysis
(measured 3.9 s against 1.7 s of CPU on the same fits). numpy and scipy each load their own
OpenBLAS; threadpoolctl limits every loaded BLAS and restores the counts afterwards. The numbers
did not change (a warm reproduce wrote reports/ byte for byte as before).
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits


def one_blas_thread():  # -> a context manager that also decorates
    """One thread in every loaded BLAS within the block (or the decorated function)."""
    return threadpool_limits.wrap(limits=1, user_api="blas")
