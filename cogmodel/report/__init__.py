"""Stage 7: figures and markdown reports."""

from cogmodel.fileio import save_figure
from cogmodel.report.drawing import BLOCK_COLOURS, draw_scene

__all__ = ["BLOCK_COLOURS", "draw_scene", "save_figure"]
