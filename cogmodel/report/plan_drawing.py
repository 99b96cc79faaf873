"""Keyframe drawings of a plan's motion, in the spirit of the paper's Figure 3 (side view).

One panel per timestamp (and the initial scene): the blocks at the end of the timestamp (held
ones dashed), both arms projected on the image plane (shoulder - elbow - wrist - palm - fingers)
and the path of each moving hand's grasp centre during the timestamp.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cogmodel.fileio import save_figure
from cogmodel.geometry import ARMS, Motion, robot
from cogmodel.report.drawing import draw_scene
from cogmodel.scene import Problem

ARM_COLOURS = dict(zip(ARMS, ("#4c72b0", "#dd8452"), strict=True))


def _draw_arms(ax, q: np.ndarray) -> None:
    rob = robot()
    for arm in ARMS:
        pts = rob.arm_points(q, arm)
        ax.plot(
            pts[:, 0], pts[:, 2], "-o", color=ARM_COLOURS[arm], lw=2.5, ms=3, alpha=0.8, zorder=5
        )


def plan_figure(motion: Motion, problem: Problem) -> Figure:
    """The figure: the initial scene, then one panel per executed timestamp."""
    steps_per_t = motion.steps // max(len(motion.configurations), 1)
    scenes = [problem.initial, *motion.configurations]
    helds = [frozenset(), *motion.held]
    n = len(scenes)
    fig = Figure(figsize=(2.4 * n, 3.2))
    for i, (scene, held) in enumerate(zip(scenes, helds, strict=True)):
        ax = fig.add_subplot(1, n, i + 1)
        k = i * steps_per_t
        draw_scene(ax, scene, held=held)
        if i:
            moves = "\n".join(str(m) for m in motion.plan.at(i))
            ax.set_title(f"t={i}\n{moves}", fontsize=7)
            for arm in ARMS:
                path = motion.hands[arm][k - steps_per_t : k + 1]
                if np.ptp(path[:, :2], axis=0).max() > 1e-4:
                    ax.plot(path[:, 0], path[:, 1], ":", color=ARM_COLOURS[arm], lw=1, zorder=6)
        else:
            ax.set_title("initial", fontsize=7)
        _draw_arms(ax, motion.trajectory[k])
        ax.set_xlim(-0.32, 0.32)
        ax.set_ylim(-0.02, 0.62)
    if not motion.feasible:
        fig.suptitle(f"infeasible: {motion.reason}", fontsize=8, color="#b00020")
    fig.tight_layout()
    return fig


def save_plan_drawing(motion: Motion, problem: Problem, path: str | Path) -> Path:
    """Write the keyframe drawing as PNG (atomically)."""
    return save_figure(plan_figure(motion, problem), path)
