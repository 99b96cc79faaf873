"""Stage 2: symbolic plans: states, moves, search (enumeration, MCTS), schedules, solutions.

Modules: :mod:`~cogmodel.symbolic.names` (hands, plan sets, Fix rules), :mod:`~.plan` (moves
and timestamped plans), :mod:`~.world` (a problem's world from its scenes), :mod:`~.state`
(state entries and queries), :mod:`~.rules` (move preconditions and effects), :mod:`~.schedule`
(timestamps, one timestamp's execution, solution identity), :mod:`~.search` (solution sets).
"""

from cogmodel.symbolic.names import FIX_RULES, HANDS, PLAN_SETS, FixRule, PlanSet
from cogmodel.symbolic.plan import Move, Plan, Step
from cogmodel.symbolic.rules import applicable, apply, legal_moves, why_not
from cogmodel.symbolic.schedule import (
    Scheduler,
    canonical,
    linearize,
    mirrored,
    relabel,
    replay,
    schedule,
)
from cogmodel.symbolic.search import (
    Budget,
    SearchStats,
    SolutionSet,
    enumerate_solutions,
    mcts_solutions,
    shortest_length,
    solve,
)
from cogmodel.symbolic.state import FIXED, Fixed, Held, Resting, State, Status, is_goal
from cogmodel.symbolic.world import PlanningError, World, world, world_from_scene

__all__ = [
    "FIXED",
    "FIX_RULES",
    "HANDS",
    "PLAN_SETS",
    "Budget",
    "FixRule",
    "Fixed",
    "Held",
    "Move",
    "Plan",
    "PlanSet",
    "PlanningError",
    "Resting",
    "Scheduler",
    "SearchStats",
    "SolutionSet",
    "State",
    "Status",
    "Step",
    "World",
    "applicable",
    "apply",
    "canonical",
    "enumerate_solutions",
    "is_goal",
    "legal_moves",
    "linearize",
    "mcts_solutions",
    "mirrored",
    "relabel",
    "replay",
    "schedule",
    "shortest_length",
    "solve",
    "why_not",
    "world",
    "world_from_scene",
]
