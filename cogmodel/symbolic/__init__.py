"""Stage 2: symbolic plans: states, moves, search (enumeration, MCTS), schedules, solutions."""

from cogmodel.symbolic.plan import HANDS, Move, Plan, Step
from cogmodel.symbolic.schedule import canonical, mirrored, relabel, schedule
from cogmodel.symbolic.search import (
    Budget,
    SearchStats,
    SolutionSet,
    enumerate_solutions,
    mcts_solutions,
    shortest_length,
    solve,
)
from cogmodel.symbolic.state import (
    PLAN_SETS,
    PlanningError,
    PlanSet,
    State,
    World,
    applicable,
    apply,
    is_goal,
    legal_moves,
    why_not,
    world,
    world_from_scene,
)

__all__ = [
    "HANDS",
    "PLAN_SETS",
    "Budget",
    "Move",
    "Plan",
    "PlanSet",
    "PlanningError",
    "SearchStats",
    "SolutionSet",
    "State",
    "Step",
    "World",
    "applicable",
    "apply",
    "canonical",
    "enumerate_solutions",
    "is_goal",
    "legal_moves",
    "mcts_solutions",
    "mirrored",
    "relabel",
    "schedule",
    "shortest_length",
    "solve",
    "why_not",
    "world",
    "world_from_scene",
]
