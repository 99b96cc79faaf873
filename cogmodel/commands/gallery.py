"""Draw every problem (initial | target side views) into a markdown gallery."""

from __future__ import annotations

import argparse
from pathlib import Path

from matplotlib.figure import Figure

from cogmodel.commands import add_out_option, add_problems_option, output_folder
from cogmodel.fileio import atomic_write, display_path, save_figure
from cogmodel.report import draw_scene
from cogmodel.scene import DEFAULT_PROBLEMS, ProblemSet, load_problems


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_problems_option(parser)
    add_out_option(parser, "problems.md and problems/", "problems")


def write_gallery(ps: ProblemSet, out: Path) -> Path:
    """Write OUT/problems/problem_NN.png for each problem and OUT/problems.md listing them."""
    lines = [
        "# Problems",
        "",
        f"Side views of `{display_path(ps.source)}` (x along the table, z up, metres; green",
        "squares are the spots). Compare with the photos in the paper's problem images.",
        "",
    ]
    for p in ps.problems:
        fig = Figure(figsize=(6.0, 3.2))
        axes = fig.subplots(1, 2)
        draw_scene(axes[0], p.initial, title=f"initial: configuration {p.initial.id}")
        draw_scene(axes[1], p.target, title=f"target: configuration {p.target.id}")
        fig.suptitle(f"Problem {p.id}", fontsize=11)
        name = f"problem_{p.id:02d}.png"
        save_figure(fig, out / "problems" / name)
        lines += [f"## Problem {p.id}", "", f"![Problem {p.id}](problems/{name})", ""]
    return atomic_write(out / "problems.md", "\n".join(lines))


def run(args: argparse.Namespace) -> int:
    problems = load_problems(args.problems)
    out = output_folder(args, "gallery", [("--problems", DEFAULT_PROBLEMS)])
    out.check(["problems.md"])
    with out.replace() as staging:
        write_gallery(problems, staging)
    print(f"wrote {len(out.written)} files to {display_path(out.path)}")
    return 0
