"""The minimal plans of the paper's problems are executable by the robot (slow: about 2 minutes).

People execute every one of these plans easily, so an infeasible one is a limitation of the robot
model or the solver. As in the model's rollouts, a plan counts as executable when its own hand
assignment or its mirror image is.
"""

from __future__ import annotations

import pytest

from cogmodel.geometry import execute
from cogmodel.scene import load_problems
from cogmodel.symbolic import mirrored, solve

PROBLEMS = load_problems()
CASES = [(p.id, kind) for p in PROBLEMS.problems for kind in ("one", "two")]


def minimal_plan(problem, kind: str):
    """The shortest one- or two-hand plan of the efficient set (None if there is none)."""
    pool = [p for p in solve(problem, "efficient").plans if p.one_hand == (kind == "one")]
    return min(pool, key=lambda p: (p.makespan, len(p.steps))) if pool else None


@pytest.mark.slow
@pytest.mark.parametrize(("problem_id", "kind"), CASES)
def test_minimal_plan_is_executable(problem_id, kind):
    problem = PROBLEMS.problem(problem_id)
    plan = minimal_plan(problem, kind)
    if plan is None:
        pytest.skip(f"problem {problem_id} has no {kind}-hand plan")
    motion = execute(plan, problem)
    if not motion.feasible:
        motion = execute(mirrored(plan), problem)
    assert motion.feasible, f"problem {problem_id} {kind}-hand: {motion.reason}"
    assert len(motion.configurations) == plan.makespan
    assert motion.effort > 0
