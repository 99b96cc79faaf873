"""Stage 7: figures and markdown reports."""

from cogmodel.report.drawing import BLOCK_COLOURS, draw_scene, write_figure

__all__ = ["BLOCK_COLOURS", "draw_scene", "write_figure"]
