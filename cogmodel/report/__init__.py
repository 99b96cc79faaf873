"""Stage 7: figures, tables and markdown reports.

``write_report(analysis, out)`` writes report.md, its CSV twins and figures for any
:class:`~cogmodel.fitting.Analysis`; ``write_run_tables(run, out, betas)`` writes a
:class:`~cogmodel.model.predict.ModelRun`'s solutions.csv and predictions.csv.

The names below load their module on first use (PEP 562): ``cogmodel predict`` writes its
tables through :mod:`cogmodel.report.tables` without importing the fitting layer and
statsmodels (2.5 s) that the report needs.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Where each public name of the package is defined.
_HOME = {
    "BLOCK_COLOURS": "cogmodel.report.drawing",
    "draw_scene": "cogmodel.report.drawing",
    "render_figures": "cogmodel.report.report",
    "save_figure": "cogmodel.fileio",
    "write_report": "cogmodel.report.report",
    "write_run_tables": "cogmodel.report.tables",
}

__all__ = sorted(_HOME)


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_HOME[name]), name)
