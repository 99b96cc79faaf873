"""Specification curve: the paper's claims under every combination of its open modelling choices.

Writes specifications.csv (one row per specification, variant and experiment),
specifications.md (one sentence per claim, every specification) and fig_specifications.png.
Predictions go through the normal cache; ``--quick`` runs a small subset (tests, CI) and
``--only CHOICE=A,B`` the part of the grid with those options.
"""

from __future__ import annotations

import argparse
import shlex
import time

from cogmodel.commands import add_problems_option, check_cache, output_folder
from cogmodel.errors import CogmodelError
from cogmodel.fileio import display_path
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.scene import DEFAULT_PROBLEMS

#: Default bootstrap samples: each of the grid's thousands of fits is refitted in every sample,
#: so fewer than ``reproduce``'s 10,000; p is resolved to 1 / 1000.
DEFAULT_SAMPLES = 1000


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_problems_option(parser)
    parser.add_argument(
        "--data", default=str(DEFAULT_DATA), metavar="FILE", help="data file (default: the paper's)"
    )
    parser.add_argument(
        "--out",
        metavar="DIR",
        help="output folder (default: reports/, for the paper's problems and data only)",
    )
    parser.add_argument(
        "--samples",
        type=_positive,
        default=DEFAULT_SAMPLES,
        metavar="N",
        help=f"bootstrap samples (default {DEFAULT_SAMPLES})",
    )
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="bootstrap seed")
    parser.add_argument(
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help="processes for the predictions and fits not in the cache (default 1)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="a small subset of specifications (tests, CI)"
    )
    parser.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="CHOICE=A,B",
        help="only the specifications with these options (repeatable), e.g. max_extra_moves=0,2",
    )
    parser.add_argument("--cache-dir", metavar="DIR", help="prediction cache folder")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def parse_only(items: list[str]) -> dict[str, list[object]]:
    """``["max_extra_moves=0,2"]`` -> ``{"max_extra_moves": [0, 2]}``, typed like the options."""
    from cogmodel.multiverse import CHOICES

    only: dict[str, list[object]] = {}
    for item in items:
        name, sep, values = item.partition("=")
        if not sep or name not in CHOICES:
            raise CogmodelError(
                f"--only {item!r}: expected CHOICE=A,B with CHOICE one of {', '.join(CHOICES)}"
            )
        kind = type(CHOICES[name][0])
        try:
            only[name] = [kind(v) for v in values.split(",")]
        except ValueError:
            raise CogmodelError(f"--only {item!r}: values must be {kind.__name__}") from None
    return only


def command_line(args: argparse.Namespace) -> str:
    parts = ["cogmodel", "multiverse", "--problems", display_path(args.problems)]
    parts += ["--data", display_path(args.data), "--samples", str(args.samples)]
    parts += ["--seed", str(args.seed)]
    parts += ["--quick"] if args.quick else []
    for item in args.only:
        parts += ["--only", item]
    return shlex.join(parts)


def grid(args: argparse.Namespace) -> tuple[list, object, list]:
    """The observed problems, the data and the selected specifications (checked, nothing run)."""
    from cogmodel import multiverse
    from cogmodel.scene import load_problems

    problem_set = load_problems(args.problems)
    data = load_human_data(args.data, problem_set)
    wanted = set(data["problem"])
    problems = [p for p in problem_set.problems if p.id in wanted]
    return problems, data, multiverse.select(parse_only(args.only), args.quick)


def compute(args: argparse.Namespace, problems: list, data: object, specs: list):
    """Every specification's fits and claim tests (the expensive part)."""
    from cogmodel import multiverse

    return multiverse.run(
        problems,
        data,
        specs,
        n_samples=args.samples,
        seed=args.seed,
        cache_dir=args.cache_dir,
        n_jobs=args.jobs,
        progress=not args.no_progress,
    )


def run(args: argparse.Namespace) -> int:
    from cogmodel import multiverse

    start = time.perf_counter()
    problems, data, specs = grid(args)
    # the output and cache folders are checked before anything is computed
    out = output_folder(
        args, "multiverse", [("--problems", DEFAULT_PROBLEMS), ("--data", DEFAULT_DATA)]
    )
    out.check([multiverse.CSV, multiverse.MARKDOWN, multiverse.SUMMARY, multiverse.FIGURE])
    check_cache(args, out)
    print(f"{len(specs)} specifications x 4 variants on {len(problems)} problems ...", flush=True)
    result = compute(args, problems, data, specs)
    with out.replace() as staging:
        multiverse.write(result, staging, command_line(args))
    written = out.written
    timing = ", ".join(f"{k} {v:.1f} s" for k, v in result.seconds.items())
    plans = sum(multiverse.plan_counts(result).values())
    print(
        f"{len(specs)} specifications, {plans} plans; {timing}; "
        f"total {time.perf_counter() - start:.1f} s; "
        f"wrote {len(written)} files to {display_path(out.path)}"
    )
    for sentence in result.sentences():
        print(f"  {sentence}")
    return 0
