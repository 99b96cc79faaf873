"""One module per ``cogmodel`` subcommand (see cogmodel.cli), and the options they share.

Every option is checked by its ``type`` (a bad value is argparse's one-line error naming the
option, exit 2) and every output and cache location by :func:`check_outputs` before a command
computes anything, so a user's mistake costs a second, not a run.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from cogmodel.errors import OptionError
from cogmodel.fileio import OutputFolder
from cogmodel.scene import DEFAULT_PROBLEMS, Problem, ProblemSet

#: Where the paper's outputs go (the committed reports/ folder).
REPORTS = Path(__file__).resolve().parents[2] / "reports"


class HelpFormatter(argparse.HelpFormatter):
    """Shows every option's default in ``--help``, unless its help already says it (or there is
    none to show: a flag, an option that is off unless given)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            "default" in text
            or any(action.default is d for d in (None, False, argparse.SUPPRESS))
            or not (action.option_strings or action.nargs in ("?", "*"))
        ):
            return text
        return f"{text} (default: %(default)s)"


def integer(minimum: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer of at least ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        return value

    parse.__name__ = "integer"  # argparse names the type in its messages
    return parse


def number(minimum: float, *, strict: bool = False) -> Callable[[str], float]:
    """An argparse ``type``: a finite number of at least (``strict``: above) ``minimum``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value) or value < minimum or (strict and value == minimum):
            bound = "above" if strict else "at least"
            raise argparse.ArgumentTypeError(f"must be a finite number {bound} {minimum:g}")
        return value

    parse.__name__ = "number"
    return parse


def jobs(text: str) -> int:
    """``--jobs``: a number of processes, or -1 for one per core (0 would mean none)."""
    value = integer(-1)(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be -1 (one per core) or at least 1, got 0")
    return value


def add_problems_option(parser: argparse.ArgumentParser) -> None:
    """``--problems PATH``: every command reads the paper's set unless given another file."""
    parser.add_argument(
        "--problems",
        default=str(DEFAULT_PROBLEMS),
        metavar="PATH",
        help="problem file (default: the paper's set, problems/paper.toml)",
    )


def add_out_option(parser: argparse.ArgumentParser, what: str, inputs: str) -> None:
    """``--out DIR``: reports/ only for the paper's inputs, so a run on a researcher's own files
    never overwrites the paper's report."""
    parser.add_argument(
        "--out",
        metavar="DIR",
        help=f"folder for {what} (default: reports/ for the paper's {inputs}; required with "
        "other files)",
    )


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """``--jobs``, ``--cache-dir``, ``--no-cache`` and ``--quiet``: how predictions are run."""
    parser.add_argument(
        "--jobs",
        type=jobs,
        default=-1,
        metavar="N",
        help="processes for the predictions, fits and figures not in the cache (-1: one per "
        "core; the results do not depend on it)",
    )
    parser.add_argument(
        "--cache-dir",
        metavar="DIR",
        help="disk cache (default: $COGMODEL_CACHE or .cache/cogmodel in the repository)",
    )
    parser.add_argument("--no-cache", action="store_true", help="compute everything afresh")
    parser.add_argument(
        "--quiet", action="store_true", help="no progress bars or summary, only errors and warnings"
    )


def add_variant_options(parser: argparse.ArgumentParser, presets: list[str]) -> None:
    """``--variants NAME ...`` (presets) and ``--variant-file FILE`` (a module's ``VARIANTS``)."""
    parser.add_argument(
        "--variants",
        nargs="+",
        choices=presets,
        metavar="NAME",
        help=f"preset variants (default: all of {', '.join(presets)}, unless --variant-file)",
    )
    parser.add_argument(
        "--variant-file",
        metavar="FILE",
        help="Python file defining VARIANTS, a list of cogmodel.variants.Variant: run them "
        "beside the presets named by --variants (alone if --variants is not given)",
    )


def selected_variants(args: argparse.Namespace) -> list:
    """The presets asked for, then the variant file's; names must be unique across both."""
    from cogmodel.errors import CogmodelError
    from cogmodel.model.variant_file import load_variant_file
    from cogmodel.model.variants import PRESETS, preset

    custom = list(load_variant_file(args.variant_file)) if args.variant_file else []
    for v in custom:
        if v.name in PRESETS and v != PRESETS[v.name]:
            raise CogmodelError(
                f"{args.variant_file}: variant {v.name!r} has the name of a preset but other "
                "parts; rename it"
            )
    names = args.variants or ([] if custom else list(PRESETS))
    presets = [preset(name) for name in dict.fromkeys(names)]
    # a custom variant named like a selected preset is that preset (checked above): once
    return presets + [v for v in custom if v.name not in names]


def output_folder(
    args: argparse.Namespace, owner: str, inputs: Sequence[tuple[str, Path]]
) -> OutputFolder:
    """The command's ``--out`` folder; without ``--out``, reports/ if every input is the paper's
    (``inputs``: (option, default path) pairs), else a one-line error asking for ``--out``."""
    if args.out is not None:
        return OutputFolder(args.out, owner)
    own = [
        option
        for option, default in inputs
        if Path(getattr(args, option.lstrip("-").replace("-", "_"))).resolve() != default.resolve()
    ]
    if own:
        raise OptionError(
            f"--out: required with your own {' and '.join(own)} (reports/ holds the paper's "
            "outputs); pass --out DIR"
        )
    return OutputFolder(REPORTS, owner)


def check_cache(args: argparse.Namespace, out: OutputFolder) -> None:
    """The run's cache folder is usable and not inside the output folder, which is replaced as a
    whole (checked before computing; nothing to check with --no-cache)."""
    from cogmodel.cache import Cache

    if getattr(args, "no_cache", False):  # a command without --no-cache always caches
        return
    cache = Cache(Path(args.cache_dir)) if args.cache_dir else Cache()
    label = "--cache-dir" if args.cache_dir else "cache folder"
    if cache.root.resolve().is_relative_to(out.path.resolve()):
        raise OptionError(
            f"{label} {cache.root}: inside {out.label} {out.path}, which each run replaces as a "
            "whole; keep the cache elsewhere"
        )
    cache.check(label)


def warn_unstable(problem_set: ProblemSet, problems: Iterable[Problem]) -> None:
    """A warning on stderr for each initial or target configuration that falls in DART: the
    model plans as if it stood, so its predictions for that problem mean little. Cheap (a few
    ms per configuration; the check stops once the verdict is certain)."""
    from cogmodel.physics import check_stability

    roles: dict = {}
    for p in problems:
        roles.setdefault(p.initial.id, (p.initial, []))[1].append(f"initial of problem {p.id}")
        roles.setdefault(p.target.id, (p.target, []))[1].append(f"target of problem {p.id}")
    for cid, (scene, what) in roles.items():
        result = check_stability(scene)
        if not result.stable:
            print(
                f"cogmodel: warning: {problem_set.source}: configuration {cid!r} "
                f"({', '.join(what)}) is unstable in DART (kinetic energy {result.energy:.2g} J "
                "above the 0.1 J threshold); predictions for it assume it stands",
                file=sys.stderr,
            )


class ProgressBar:
    """A ``progress(done, total)`` callback drawing a tqdm bar with ETA on stderr (only on a
    terminal, and not with ``--quiet``)."""

    def __init__(self, what: str, quiet: bool) -> None:
        self.what = what
        self.disable = True if quiet else None  # None: tqdm's own rule, off when not a terminal
        self.bar = None

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=self.what, unit="problem", disable=self.disable)
        self.bar.update(done - self.bar.n)
        if done >= total:
            self.bar.close()
