"""The QP interface of the trajectory programs: cvxpy's canonical data, reduced, on Clarabel."""

from __future__ import annotations

import math

import cvxpy as cp
import numpy as np
from scipy import sparse

from cogmodel.geometry import qp


def test_reduce_substitutes_fixed_variables_and_drops_idle_ones_and_rows_left_empty():
    # Columns: x0 (quadratic, fixed at 1 by the equality), x1 (a slack: 0 <= x1 <= 1,
    # priced), x2 (alone but c < 0: it wants to grow, so it stays), x3 (in a row with x0).
    P = sparse.csc_matrix(np.diag([2.0, 0.0, 0.0, 0.0]))
    c = np.array([0.0, 5.0, -1.0, 1.0])
    A = sparse.csc_matrix(
        np.array(
            [
                [1.0, 0.0, 0.0, 0.0],  # x0 = 1
                [0.0, -1.0, 0.0, 0.0],  # x1 >= 0
                [0.0, 1.0, 0.0, 0.0],  # x1 <= 1
                [0.0, 0.0, -1.0, 0.0],  # x2 >= 0
                [0.0, 0.0, 1.0, 0.0],  # x2 <= 2
                [-1.0, 0.0, 0.0, -1.0],  # x0 + x3 >= 0, so x3 >= -1 once x0 = 1
                [0.0, 0.0, 0.0, 0.0],  # 0 <= 3: void
                [0.0, 0.0, 0.0, 0.0],  # 0 <= -1: infeasible, kept for the solver to say so
            ]
        )
    )
    b = np.array([1.0, 0.0, 1.0, 0.0, 2.0, 0.0, 3.0, -1.0])
    red = qp.reduce(P, c, A, b, zero=1, nonneg=7)
    assert red.columns.tolist() == [2, 3]
    assert red.fixed.tolist() == [0] and red.values.tolist() == [1.0]
    assert red.A.shape == (4, 2) and red.zero == 0 and red.nonneg == 4
    assert red.b.tolist() == [0.0, 2.0, 1.0, -1.0]
    assert red.c.tolist() == [-1.0, 1.0] and red.offset == 1.0  # 1/2 * 2 * 1^2
    assert red.expand(np.array([2.0, -1.0]), 4).tolist() == [1.0, 0.0, 2.0, -1.0]


def test_substituted_variables_keep_the_optimum_and_its_value():
    # The start of a path fixed by an equality (a nonzero value, coupled to the other
    # variables through the quadratic cost and a row), and a residual fixed at zero whose
    # elastic slack then bounds only itself: as in the trajectory programs.
    x = cp.Variable(4)
    residual, tilt = cp.Variable(), cp.Variable(nonneg=True)
    target = np.array([0.3, -0.2, 0.5, 1.0])
    cost = cp.sum_squares(cp.diff(x) - 0.1) + cp.sum_squares(x - target)
    cost += cp.square(residual) + 100 * tilt
    constraints = [x[0] == 0.7, x[3] - x[0] <= 0.2, residual == 0, residual <= 0.05 + tilt]
    problem = cp.Problem(cp.Minimize(cost), constraints)
    data = qp.problem_data(problem, x)
    red = qp.reduce(data.P, data.c, data.A, data.b, data.zero, data.nonneg)
    assert len(red.fixed) >= 2 and len(red.columns) <= len(data.c) - 3  # x0, residual, tilt
    ours = qp.solve(problem, x)
    problem.solve(solver=cp.CLARABEL, **qp.CLARABEL_SETTINGS)
    assert ours.status == "optimal" and ours.value[0] == 0.7
    assert np.allclose(ours.value, x.value, atol=1e-6)
    assert math.isclose(ours.objective, problem.value, rel_tol=1e-7)


def test_solve_reads_the_variable_as_cvxpy_would_and_reports_infeasibility():
    x = cp.Variable(3)
    slack = cp.Variable(2, nonneg=True)
    target, floor = cp.Parameter(3), cp.Parameter(2)
    cost = cp.sum_squares(x - target) + 10 * cp.sum(slack)
    problem = cp.Problem(cp.Minimize(cost), [x[:2] + slack >= floor, x <= 5])
    # The floor binds x0 (its slack is dearer than the squared miss); x1 is clear of it; x2
    # is cut at 5. Equal to cvxpy's own solve within the solver's tolerances.
    for values in ([0.0, 3.0, 2.0], [4.0, -3.0, 7.0]):
        target.value, floor.value = np.array(values), np.array([1.0, -4.0])
        ours = qp.solve(problem, x)
        problem.solve(solver=cp.CLARABEL, **qp.CLARABEL_SETTINGS)
        assert ours.status == "optimal"
        assert np.allclose(ours.value, x.value, atol=1e-5)
        assert math.isclose(ours.objective, problem.value, rel_tol=1e-5, abs_tol=1e-8)
    infeasible = cp.Problem(cp.Minimize(cost), [x >= floor[0] + 1, x <= floor[1]])
    out = qp.solve(infeasible, x)
    assert out.status == "infeasible" and out.value is None and out.objective == math.inf


def test_clarabel_statuses_are_named_as_cvxpy_names_them():
    from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import CLARABEL

    assert qp.STATUS == CLARABEL.STATUS_MAP
