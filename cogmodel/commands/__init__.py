"""One module per ``cogmodel`` subcommand (see cogmodel.cli), and the options they share."""

from __future__ import annotations

import argparse

from cogmodel.scene import DEFAULT_PROBLEMS


def add_problems_option(parser: argparse.ArgumentParser) -> None:
    """``--problems PATH``: every command reads the paper's set unless given another file."""
    parser.add_argument(
        "--problems",
        default=str(DEFAULT_PROBLEMS),
        metavar="PATH",
        help="problem file (default: the paper's set, problems/paper.toml)",
    )
