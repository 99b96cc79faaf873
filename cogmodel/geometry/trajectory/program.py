"""The quadratic program of one SCP iteration, as a cvxpy template with Parameters (built
once per structure and re-solved), and its elastic form."""

from __future__ import annotations

from functools import cache

import cvxpy as cp
import numpy as np
from scipy import sparse

from cogmodel.geometry import qp
from cogmodel.geometry.robot import ARMS, robot
from cogmodel.geometry.trajectory.segment import TrajectorySettings

PLANAR_WEIGHT = 1.0
#: Price per metre of a violated collision row in the elastic program: far above what a
#: millimetre of clearance is worth to the smoothness cost, so that it only violates a row it
#: cannot meet within the trust region.
ELASTIC_PRICE = 1000.0
TILT_FREE = 0.5  # share of the allowed tilt that the elastic program leaves unpriced


def smoothness(T: int, n: int) -> sparse.csr_matrix:
    """Squared accelerations of the (T+1, n) joint path (row-major vector), the start and end
    repeated (KOMO's prefix, so that the motion starts and ends at rest), as one PSD matrix."""
    D = sparse.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(T - 1, T + 1)).tolil()
    ends = sparse.lil_matrix((2, T + 1))
    ends[0, 0], ends[0, 1], ends[1, T - 1], ends[1, T] = -1.0, 1.0, -1.0, 1.0
    D = sparse.vstack([D, ends]).tocsr()
    return sparse.kron(D.T @ D, sparse.identity(n)).tocsr()


def _repeat_rows(n: int, times: int) -> sparse.csr_matrix:
    """(n * times, n): each of n rows repeated ``times`` times in a row."""
    return sparse.kron(sparse.identity(n), np.ones((times, 1))).tocsr()


def max_steps(n_arms: int, settings: TrajectorySettings) -> np.ndarray:
    """Largest joint change per step (6 * n_arms,) of the moving arms: their velocity limits
    (both arms alike) over one time step."""
    return np.tile(robot().velocity[robot().arm_dofs(ARMS[0])], n_arms) * settings.dt


class Program:
    """The parametrised QP for a structure; re-solved with new Parameter values each iteration.

    Written so that cvxpy hands Clarabel the QP as it is: the smoothness cost is one constant
    quadratic form of the joint vector, limits are two-sided linear rows (``abs`` would add an
    auxiliary variable per entry), and only the planarity residuals get auxiliary variables.
    """

    def __init__(self, n_arms: int, rows: int, depart: tuple[bool, ...], arrive, settings):
        T, k, n = settings.steps, settings.waypoint_steps, 6 * n_arms
        self.rows = rows  # collision rows per step
        self.solution: np.ndarray | None = None  # the joints (T+1, n) of the last solve
        self.objective = np.inf  # and its optimum
        self.x = cp.Variable((T + 1) * n)
        self.Q = cp.reshape(self.x, (T + 1, n), order="C")
        self.q0 = cp.Parameter(n)
        # Joint limits intersected with the trust region around the last iterate, per step.
        self.lo = cp.Parameter((T + 1, n))
        self.hi = cp.Parameter((T + 1, n))
        self.limits: tuple[np.ndarray, np.ndarray] = (np.empty(n), np.empty(n))
        self.end_A = [cp.Parameter((6, 6)) for _ in range(n_arms)]
        self.end_c = [cp.Parameter(6) for _ in range(n_arms)]
        self.dep_A = [cp.Parameter((3, 6)) if d else None for d in depart]
        self.dep_c = [cp.Parameter(3) if d else None for d in depart]
        self.arr_A = [cp.Parameter((3, 6)) if a else None for a in arrive]
        self.arr_c = [cp.Parameter(3) if a else None for a in arrive]
        # One Parameter per kind, sliced per step: fewer Parameters, less cvxpy overhead.
        m = 2 * n_arms
        self.G = cp.Parameter(((T - 1) * rows, n))
        self.h = cp.Parameter((T - 1) * rows)
        self.P = cp.Parameter(((T - 1) * m, n))
        self.p = cp.Parameter((T - 1) * m)
        Q = self.Q
        residual = cp.Variable((T - 1) * m)
        self.smoothness = smoothness(T, n)
        self.out_of_plane = settings.out_of_plane
        objective = cp.quad_form(self.x, self.smoothness, assume_PSD=True) + (
            PLANAR_WEIGHT * cp.sum_squares(residual)
        )
        vstep = np.ones((T, 1)) @ max_steps(n_arms, settings).reshape(1, n)
        step = Q[1:] - Q[:-1]
        cons = [
            Q[0] == self.q0,
            self.lo <= Q,
            self.hi >= Q,
            step <= vstep,
            step >= -vstep,
        ]
        for a in range(n_arms):
            sl = slice(6 * a, 6 * a + 6)
            cons.append(self.end_A[a] @ Q[T, sl] == self.end_c[a])
            if depart[a]:
                cons.append(self.dep_A[a] @ Q[k, sl] == self.dep_c[a])
            if arrive[a]:
                cons.append(self.arr_A[a] @ Q[T - k, sl] == self.arr_c[a])
        # Row r of G and P acts on the joints of its own step: one elementwise product with the
        # steps repeated, not a constraint per step (fewer constraints, less cvxpy overhead).
        inner = Q[1:T]
        cons.append(
            residual == cp.sum(cp.multiply(self.P, _repeat_rows(T - 1, m) @ inner), axis=1) - self.p
        )
        clearance = cp.sum(cp.multiply(self.G, _repeat_rows(T - 1, rows) @ inner), axis=1)
        self.problem = cp.Problem(cp.Minimize(objective), [*cons, clearance >= self.h])
        # Its elastic form (same Parameters): every collision row may be violated at an exact
        # L1 price, so that an iterate whose linearisation has no collision-free step within
        # the trust region still moves to the least-violating one (SNOPT's elastic mode).
        # Its planarity residuals are priced the same way beyond half the allowed tilt: else
        # the price makes turning a loaded hand out of the image plane (which its
        # linearisation underrates) the cheap way out of the collision rows.
        slack = cp.Variable((T - 1) * rows, nonneg=True)
        tilt = cp.Variable((T - 1) * m, nonneg=True)
        self.elastic = cp.Problem(
            cp.Minimize(objective + ELASTIC_PRICE * (cp.sum(slack) + cp.sum(tilt))),
            [
                *cons,
                clearance + slack >= self.h,
                residual <= TILT_FREE * settings.out_of_plane + tilt,
                residual >= -TILT_FREE * settings.out_of_plane - tilt,
            ],
        )

    def solve(self, elastic: bool = False) -> str:
        """Solve at the current Parameter values (see :mod:`cogmodel.geometry.qp`): the status
        ("optimal", "infeasible", ...), with the joints (T+1, n) left in ``solution`` and the
        optimum in ``objective``."""
        out = qp.solve(self.elastic if elastic else self.problem, self.x)
        self.solution = None if out.value is None else out.value.reshape(self.Q.shape)
        self.objective = out.objective
        return out.status


@cache
def program_for(n_arms: int, rows: int, depart, arrive, settings: TrajectorySettings) -> Program:
    return Program(n_arms, rows, depart, arrive, settings)
