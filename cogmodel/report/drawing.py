"""Side views of scenes (the camera's image plane), in metres with equal aspect.

Reused for problem galleries and plan drawings, so it draws onto a given axes and owns nothing
else. Figures are written atomically with the Agg backend.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from matplotlib.axes import Axes
from matplotlib.patches import Polygon

from cogmodel.scene import Scene

#: Fill colours for the colour names used in problem files (others are passed to matplotlib).
BLOCK_COLOURS: dict[str, str] = {"red": "#d7263d", "yellow": "#f2c12e", "blue": "#1b2a6b"}


def draw_scene(
    ax: Axes,
    scene: Scene,
    *,
    held: frozenset[str] = frozenset(),
    alpha: float = 1.0,
    title: str | None = None,
    labels: bool = True,
    table: bool = True,
) -> None:
    """Draw the table line, its spots and every block as a rotated rectangle.

    ``held`` blocks are drawn with a thick dashed outline (a hand holds them); ``alpha`` fades a
    whole scene (e.g. a plan's earlier state under its later one). ``table=False`` draws only
    the blocks, to overlay a scene on another.
    """
    t = scene.table
    if table:
        ax.plot([t.x_min, t.x_max], [0, 0], color="0.3", lw=1.5, zorder=1)
        ax.plot(t.spots, [0] * len(t.spots), "s", color="#2e8b57", ms=4, zorder=2)
    for b in scene.blocks:
        is_held = b.name in held
        ax.add_patch(
            Polygon(
                b.corners(),
                closed=True,
                facecolor=BLOCK_COLOURS.get(b.colour, b.colour),
                edgecolor="black" if is_held else "0.15",
                lw=2.0 if is_held else 0.6,
                ls="--" if is_held else "-",
                alpha=alpha,
                zorder=3,
            )
        )
        if labels:
            text = "white" if b.colour == "blue" else "black"
            ax.text(
                b.pose.x,
                b.pose.z,
                b.name,
                ha="center",
                va="center",
                fontsize=7,
                color=text,
                alpha=alpha,
                zorder=4,
            )
    ax.set_aspect("equal")
    ax.set_xlim(-0.16, 0.16)
    top = max(0.32, max(float(b.corners()[:, 1].max()) for b in scene.blocks) + 0.02)
    ax.set_ylim(-0.02, top)
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)
    if title:
        ax.set_title(title, fontsize=9)
