"""Atomic, deterministic output: every file cogmodel writes goes through here.

A file is written to a temporary file in its own folder and renamed into place, so a crash never
leaves a half-written output. Figures are saved without the software/date metadata, so the same
figure gives the same bytes (reports are byte-for-byte reproducible).
"""

from __future__ import annotations

import csv
import io
import os
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # matplotlib is slow to import; only figures need it
    from matplotlib.figure import Figure


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_rows(path: str | Path, columns: Sequence[str], rows: Iterable[dict[str, object]]) -> Path:
    """Write dict rows as a CSV with a header, atomically: never a half-written table."""
    buf = io.StringIO(newline="")
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return atomic_write(path, buf.getvalue())


def save_figure(fig: Figure, path: str | Path, dpi: int = 100) -> Path:
    """Save a PNG atomically and without metadata that would change from run to run."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return atomic_write(path, buf.getvalue())


def display_path(path: str | Path) -> str:
    """A path as reports show it: relative to the working directory when inside it.

    Keeps generated reports identical across clones in different folders.
    """
    path = Path(path).resolve()
    try:
        return path.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return path.as_posix()
