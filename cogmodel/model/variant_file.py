"""Variants from a researcher's own Python file: a module that defines ``VARIANTS``.

    # my_variants.py
    from cogmodel.variants import FULL_EFFICIENT, SumRule
    VARIANTS = [FULL_EFFICIENT.swap("full-efficient-lapse", choice=SumRule(lapse=0.1))]

``cogmodel reproduce --variant-file my_variants.py`` predicts, fits and reports them like the
presets. Running the file is running the user's code; every mistake in it (a syntax error, a
missing or malformed ``VARIANTS``, a name used twice) is one line naming the file.
"""

from __future__ import annotations

import importlib.util
import sys
import traceback
from pathlib import Path

from cogmodel.errors import CogmodelError
from cogmodel.model.variants import Variant


def load_variant_file(path: str | Path) -> tuple[Variant, ...]:
    """The ``VARIANTS`` a Python file defines, checked: Variant values with unique names."""
    path = Path(path)
    if not path.is_file():
        raise CogmodelError(f"{path}: no such variant file")
    spec = importlib.util.spec_from_file_location(f"_cogmodel_variants_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise CogmodelError(f"{path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    # Registered while it runs (dataclasses look their module up), then removed again: the
    # module cannot be imported by name in a worker, so its classes travel by value.
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's code: report where it failed, in one line
        frame = traceback.extract_tb(exc.__traceback__)[-1]
        where = f"line {frame.lineno}" if Path(frame.filename) == path else frame.filename
        raise CogmodelError(f"{path}: {type(exc).__name__} at {where}: {exc}") from None
    finally:
        sys.modules.pop(spec.name, None)
    variants = getattr(module, "VARIANTS", None)
    if variants is None:
        raise CogmodelError(f"{path}: defines no VARIANTS (a list of cogmodel.variants.Variant)")
    if not isinstance(variants, list | tuple) or not variants:
        raise CogmodelError(f"{path}: VARIANTS must be a non-empty list of Variant")
    for i, v in enumerate(variants):
        if not isinstance(v, Variant):
            raise CogmodelError(f"{path}: VARIANTS[{i}] is a {type(v).__name__}, not a Variant")
    names = [v.name for v in variants]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise CogmodelError(f"{path}: VARIANTS names {', '.join(twice)} more than once")
    return tuple(variants)
