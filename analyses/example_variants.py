"""Custom variants for `cogmodel reproduce --variant-file analyses/example_variants.py`.

A researcher's own model, built from the public parts in `cogmodel.variants`: a choice rule that
compares only the cheapest plan of each class ("people consider the best way with one hand and
the best way with two"), with a lapse that the fit estimates, on the paper's full model.

    .venv/bin/cogmodel reproduce --variant-file analyses/example_variants.py \
        --variants full-efficient --out /tmp/example_report
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy.special import expit

from cogmodel.variants import (
    BETA,
    FULL_EFFICIENT,
    LAPSE,
    Parameter,
    SolutionCosts,
    check_lapse,
    degenerate,
    mix_lapse,
    normalise_betas,
)


@dataclass(frozen=True)
class CheapestRule:
    """Softmax over the two classes, each scored by its cheapest solution."""

    lapse: float = 0.0
    beta: float = 1.0
    parameters: ClassVar[tuple[Parameter, ...]] = (BETA, LAPSE)

    def __post_init__(self) -> None:
        check_lapse(self.lapse)

    def p_one(
        self, solutions: SolutionCosts, betas: np.ndarray | float | None = None
    ) -> np.ndarray:
        b = normalise_betas(self.beta if betas is None else betas)
        p = degenerate(solutions, b.size)
        if p is None:
            one, two = solutions.split()
            p = expit(b * (two.min() - one.min()))
        return mix_lapse(p, self.lapse)


#: A non-zero lapse marks it as free: the fit estimates it in [0, 0.99], starting from a grid.
VARIANTS = [
    FULL_EFFICIENT.swap("full-efficient-cheapest", choice=CheapestRule(lapse=0.05)),
]
