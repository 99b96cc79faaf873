"""The ``cogmodel`` command. It only parses arguments and calls the API.

Each subcommand lives in ``cogmodel/commands/<name>.py`` with ``add_arguments(parser)`` and
``run(args) -> int``; add its module name to :data:`COMMANDS` to register it.

The error promise is kept here, in one place: a user's mistake (a file, an option, the
environment) is one line ``cogmodel: error: ...`` naming the file, field or option, exit status 2;
SIGINT and SIGTERM stop the run and its worker processes (exit 130 and 143).
"""

from __future__ import annotations

import argparse
import ast
import importlib
import signal
import sys
from pathlib import Path

from cogmodel import __version__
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
_COMMANDS_DIR = Path(__file__).resolve().parent / "commands"


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, like every other error of the command."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that it unwinds like Ctrl-C: joblib kills its
    workers, staged output folders are removed, and the old outputs stay."""


def _terminate(signum: int, frame: object) -> None:
    raise Terminated


def _summary(name: str) -> str:
    """A command's one-line summary, read from its module's source without importing it (the
    stages' engines and statsmodels take seconds to import; ``cogmodel --help`` should not)."""
    tree = ast.parse((_COMMANDS_DIR / f"{name}.py").read_text())
    return (ast.get_docstring(tree) or "").strip().splitlines()[0]


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; with ``only``, just that subcommand's options (so only its module is
    imported), else every command listed by its summary alone."""
    parser = Parser(
        prog="cogmodel",
        description="Model of how people re-arrange block towers (Yildirim et al., CogSci 2017).",
    )
    parser.add_argument("--version", action="version", version=f"cogmodel {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        doc = _summary(name)
        if name != only:
            sub.add_parser(name, help=doc)
            continue
        from cogmodel.commands import HelpFormatter

        p = sub.add_parser(name, help=doc, description=doc, formatter_class=HelpFormatter)
        module = importlib.import_module(f"cogmodel.commands.{name}")
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    command = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(command).parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return int(args._run(args) or 0)
    except CogmodelError as exc:
        print(f"cogmodel: error: {exc}", file=sys.stderr)
        return 2
    except Terminated:
        print("cogmodel: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("cogmodel: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away; that is not an error of ours.
        sys.stderr.close()
        return 0
    except OSError as exc:
        if exc.filename is None:
            raise
        # The environment refused a file we did not foresee: still one line naming it.
        print(f"cogmodel: error: {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
