"""The ``cogmodel`` command. It only parses arguments and calls the API.

Each subcommand lives in ``cogmodel/commands/<name>.py`` with ``add_arguments(parser)`` and
``run(args) -> int``; add its module name to :data:`COMMANDS` to register it.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from cogmodel.errors import CogmodelError

#: Subcommand modules under cogmodel.commands, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = (
    "problems",
    "plans",
    "stability",
    "gallery",
    "reproduce",
    "predict",
    "motion",
    "multiverse",
)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; with ``only``, just that subcommand (so only its module is imported:
    the stages' engines and statsmodels take seconds to import)."""
    parser = argparse.ArgumentParser(
        prog="cogmodel",
        description="Model of how people re-arrange block towers (Yildirim et al., CogSci 2017).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in (only,) if only in COMMANDS else COMMANDS:
        module = importlib.import_module(f"cogmodel.commands.{name}")
        doc = (module.__doc__ or "").strip().splitlines()[0]
        p = sub.add_parser(name, help=doc, description=doc)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    command = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(command).parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except CogmodelError as exc:
        print(f"cogmodel: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cogmodel: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away; that is not an error of ours.
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
