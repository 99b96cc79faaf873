"""One OpenBLAS thread while fitting: the fits' linear algebra is tiny, and threads cost more.

The fitting calls BLAS and LAPACK thousands of times on vectors of a few dozen entries (scipy's
L-BFGS-B on one to three parameters, the likelihood's products). OpenBLAS starts its threads on
such calls anyway, and on the 2-core machine their waiting doubled the CPU time of the analysis
(measured 3.9 s against 1.7 s of CPU on the same fits). numpy and scipy each load their own
OpenBLAS, so :func:`one_blas_thread` sets every loaded one, through its C API as threadpoolctl
does, and restores the counts afterwards. The numbers did not change (a warm reproduce wrote
reports/ byte for byte as before). Where no OpenBLAS is found (another BLAS, another system) it
does nothing.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

#: How the OpenBLAS builds that numpy and scipy ship name their thread-count functions.
_PREFIXES = ("scipy_openblas", "openblas")
_SUFFIXES = ("64_", "", "_")


def _loaded_openblas() -> list[tuple[ctypes._CFuncPtr, ctypes._CFuncPtr]]:
    """(get, set) of the thread count of every OpenBLAS loaded in this process (Linux)."""
    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return []
    paths = sorted(
        {
            line.split()[-1]
            for line in maps.splitlines()
            if "openblas" in line.rsplit("/", 1)[-1].lower() and ".so" in line
        }
    )
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in (p + "_%s_num_threads" + s for p in _PREFIXES for s in _SUFFIXES):
            get, set_ = getattr(lib, name % "get", None), getattr(lib, name % "set", None)
            if get is not None and set_ is not None:
                get.restype = ctypes.c_int
                out.append((get, set_))
                break
    return out


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with one thread in every loaded OpenBLAS, then restore the counts."""
    libs = _loaded_openblas()
    before = [get() for get, _ in libs]
    for _, set_ in libs:
        set_(1)
    try:
        yield
    finally:
        for (_, set_), n in zip(libs, before, strict=True):
            set_(n)
