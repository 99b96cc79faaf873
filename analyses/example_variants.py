"""Custom variants for `cogmodel reproduce --variant-file analyses/example_variants.py`.

A researcher's own model, built from the public parts in `cogmodel.variants`: a choice rule that
compares only the cheapest plan of each class ("people consider the best way with one hand and
the best way with two"), with a lapse that the fit estimates, on the paper's full model.

    .venv/bin/cogmodel reproduce --variant-file analyses/example_variants.py \
        --variants full-efficient --out /tmp/example_report
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from cogmodel.variants import FULL_EFFICIENT, ClassRule


@dataclass(frozen=True)
class CheapestRule(ClassRule):
    """Softmax over the two classes, each scored by its cheapest solution.

    :class:`ClassRule` supplies the parameters (beta, lapse), the edge cases (a class without
    solutions) and the lapse mix; the rule says only how two classes' costs compare.
    """

    def p_classes(self, one: np.ndarray, two: np.ndarray, betas: np.ndarray) -> np.ndarray:
        return expit(betas * (two.min() - one.min()))


#: A non-zero lapse marks it as free: the fit estimates it in [0, 0.99], starting from a grid.
VARIANTS = [
    FULL_EFFICIENT.swap("full-efficient-cheapest", choice=CheapestRule(lapse=0.05)),
]
