"""Declared parameters: which fields of a part a fit may change, within what bounds, in what unit.

Every part (choice rule, cost) lists its fittable fields in a class attribute ``parameters``; a
variant names them by part and field, ``"choice.beta"``, ``"cost.fall"`` (see
:meth:`cogmodel.model.variants.Variant.parameters`). Parts are frozen, so setting a value
returns a new part (:func:`set_values`), and a variant with other values is another variant.

The bounds are those of the fitting layer: a fit searches inside them and a profile-likelihood
interval stops at them. They are chosen from what the value means, not from any fit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, TypeVar

from cogmodel.errors import CogmodelError

#: Largest temperature considered; a fit that ends here prefers a deterministic choice.
BETA_MAX = 50.0

#: Short names accepted for the choice rule's parameters (and used as fits.csv columns).
ALIASES: dict[str, str] = {"beta": "choice.beta", "lapse": "choice.lapse"}

P = TypeVar("P")


@dataclass(frozen=True)
class Parameter:
    """One fittable field of a part: its name (the field), bounds, unit and meaning."""

    name: str
    lower: float
    upper: float
    unit: str
    doc: str

    def __post_init__(self) -> None:
        if not self.lower < self.upper:
            raise ValueError(f"parameter {self.name}: lower {self.lower} >= upper {self.upper}")

    @property
    def bounds(self) -> tuple[float, float]:
        return (self.lower, self.upper)

    def check(self, value: float, where: str = "") -> float:
        """``value`` as a float if it lies within the bounds, else a :class:`CogmodelError`."""
        v = float(value)
        if not (math.isfinite(v) and self.lower <= v <= self.upper):
            label = where or self.name
            raise CogmodelError(
                f"parameter {label}: {value!r} is outside its bounds "
                f"[{self.lower:g}, {self.upper:g}] ({self.unit})"
            )
        return v


def qualify(name: str) -> str:
    """The qualified name of a parameter: ``beta`` -> ``choice.beta``; others unchanged."""
    return ALIASES.get(name, name)


def short(name: str) -> str:
    """The name a fit reports: ``choice.beta`` -> ``beta``; others unchanged."""
    for alias, full in ALIASES.items():
        if name == full:
            return alias
    return name


def parameters_of(part: Any) -> tuple[Parameter, ...]:
    """The declared parameters of a part (none for a part that declares none)."""
    return tuple(getattr(type(part), "parameters", ()))


def values_of(part: Any) -> dict[str, float]:
    """The current value of each declared parameter of a part, by field name."""
    return {p.name: float(getattr(part, p.name)) for p in parameters_of(part)}


def set_values(part: P, values: Mapping[str, float], prefix: str = "") -> P:
    """A copy of ``part`` with some declared parameters changed (checked against their bounds).

    ``prefix`` (e.g. ``"cost."``) only labels the names in error messages.
    """
    if not values:
        return part
    declared = {p.name: p for p in parameters_of(part)}
    unknown = [n for n in values if n not in declared]
    if unknown:
        known = ", ".join(prefix + n for n in declared) or "none"
        raise CogmodelError(
            f"{type(part).__name__} has no parameter {', '.join(prefix + n for n in unknown)}; "
            f"its parameters: {known}"
        )
    checked = {n: declared[n].check(v, prefix + n) for n, v in values.items()}
    return replace(part, **checked)  # type: ignore[type-var]


def qualified_values(
    owner: str, values: Mapping[str, float], known: Mapping[str, Parameter]
) -> dict[str, float]:
    """``values`` by qualified name (``beta`` -> ``choice.beta``), every name one of ``known``;
    an unknown name is a :class:`CogmodelError` listing the known ones."""
    named = {qualify(n): float(v) for n, v in values.items()}
    unknown = [n for n in named if n not in known]
    if unknown:
        raise CogmodelError(
            f"variant {owner}: unknown parameter(s) {', '.join(unknown)}; "
            f"known: {', '.join(known) or 'none'}"
        )
    return named
