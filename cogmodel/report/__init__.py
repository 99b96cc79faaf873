"""Stage 7: figures, tables and markdown reports.

``write_report(analysis, out)`` writes report.md, its CSV twins and figures for any
:class:`~cogmodel.fitting.Analysis`; ``write_run_tables(run, out, betas)`` writes a
:class:`~cogmodel.model.predict.ModelRun`'s solutions.csv and predictions.csv.
"""

from cogmodel.fileio import save_figure
from cogmodel.report.drawing import BLOCK_COLOURS, draw_scene
from cogmodel.report.report import write_report
from cogmodel.report.tables import write_run_tables

__all__ = ["BLOCK_COLOURS", "draw_scene", "save_figure", "write_report", "write_run_tables"]
