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
