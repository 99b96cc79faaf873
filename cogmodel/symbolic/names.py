"""The names the symbolic layer is configured by, defined once: hands, plan sets, Fix rules.

Other packages import these instead of spelling the strings again, so a choice offered on the
command line, checked by a variant and understood by the planner is one list.
"""

from __future__ import annotations

from typing import Literal, get_args

#: The actuators, in the order the planner opens them and a plan lists them.
HANDS: tuple[str, ...] = ("handL", "handR")

#: ``efficient`` offers Place(obj, ...) only when Fix(obj, ...) is not available; ``all`` always.
PlanSet = Literal["efficient", "all"]
PLAN_SETS: tuple[PlanSet, ...] = get_args(PlanSet)

#: ``final``: Fix only onto final supports; ``relative``: the paper's Fig. 3C/D reading (see
#: :mod:`cogmodel.symbolic.rules`).
FixRule = Literal["final", "relative"]
FIX_RULES: tuple[FixRule, ...] = get_args(FixRule)
