"""The quadratic program of one SCP iteration (in its elastic form), stated in cvxpy and built
from numpy into a sparsity pattern fixed per structure (built once and re-solved)."""

from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING

import numpy as np
from scipy import sparse

from cogmodel.geometry import qp
from cogmodel.geometry.robot import ARMS, robot
from cogmodel.geometry.trajectory.segment import TrajectorySettings

if TYPE_CHECKING:
    import cvxpy as cp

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
    """The QP of a structure, re-solved with new parameter values each iteration.

    The parameters are plain arrays (``q0``, ``lo``, ``hi``, ``end_A`` ... ``p``) that the SCP
    loop sets. :meth:`model` is the program as cvxpy states it (the definition, at the current
    values); :meth:`data` builds the same canonical data Clarabel gets from cvxpy -- the same
    entries in the same rows, columns and order, which a test checks -- directly from the
    arrays into a sparsity pattern fixed per structure. That spares cvxpy's compilation of
    each structure (0.7 s for two arms, mostly its parametrised elementwise products) and its
    per-solve assembly (7 ms of a 14 ms solve).

    Written so that the QP is as cvxpy would hand it over: the smoothness cost is one constant
    quadratic form of the joint vector, limits are two-sided linear rows (``abs`` would add an
    auxiliary variable per entry), and only the planarity residuals get auxiliary variables.
    """

    def __init__(self, n_arms: int, rows: int, depart: tuple[bool, ...], arrive, settings):
        T, n = settings.steps, 6 * n_arms
        self.T, self.n, self.k, self.m = T, n, settings.waypoint_steps, 2 * n_arms
        self.rows = rows  # collision rows per step
        self.depart, self.arrive = tuple(depart), tuple(arrive)
        self.out_of_plane = settings.out_of_plane
        self.solution: np.ndarray | None = None  # the joints (T+1, n) of the last solve
        self.objective = np.inf  # and its optimum
        self.q0 = np.zeros(n)
        # Joint limits intersected with the trust region around the last iterate, per step.
        self.lo = np.zeros((T + 1, n))
        self.hi = np.zeros((T + 1, n))
        self.limits: tuple[np.ndarray, np.ndarray] = (np.empty(n), np.empty(n))
        self.end_A = [np.zeros((6, 6)) for _ in range(n_arms)]
        self.end_c = [np.zeros(6) for _ in range(n_arms)]
        self.dep_A = [np.zeros((3, 6)) if d else None for d in depart]
        self.dep_c = [np.zeros(3) if d else None for d in depart]
        self.arr_A = [np.zeros((3, 6)) if a else None for a in arrive]
        self.arr_c = [np.zeros(3) if a else None for a in arrive]
        # One array per kind, a block of rows per inner step (t = 1..T-1).
        self.G = np.zeros(((T - 1) * rows, n))
        self.h = np.zeros((T - 1) * rows)
        self.P = np.zeros(((T - 1) * self.m, n))
        self.p = np.zeros((T - 1) * self.m)
        self.smoothness = smoothness(T, n)
        self.vstep = np.ones((T, 1)) @ max_steps(n_arms, settings).reshape(1, n)
        self._layout = _Layout(self)

    def model(self) -> tuple[cp.Problem, cp.Variable]:
        """The program in cvxpy at the current values, and its joints (cvxpy imported here: the
        solving processes do not need it)."""
        import cvxpy as cp

        T, k, n, m, rows = self.T, self.k, self.n, self.m, self.rows
        x = cp.Variable((T + 1) * n)
        Q = cp.reshape(x, (T + 1, n), order="C")
        residual = cp.Variable((T - 1) * m)
        objective = cp.quad_form(x, self.smoothness, assume_PSD=True) + (
            PLANAR_WEIGHT * cp.sum_squares(residual)
        )
        step = Q[1:] - Q[:-1]
        cons = [Q[0] == self.q0, self.lo <= Q, self.hi >= Q, step <= self.vstep]
        cons.append(step >= -self.vstep)
        for a in range(n // 6):
            sl = slice(6 * a, 6 * a + 6)
            cons.append(self.end_A[a] @ Q[T, sl] == self.end_c[a])
            if self.depart[a]:
                cons.append(self.dep_A[a] @ Q[k, sl] == self.dep_c[a])
            if self.arrive[a]:
                cons.append(self.arr_A[a] @ Q[T - k, sl] == self.arr_c[a])
        # Row r of G and P acts on the joints of its own step: one elementwise product with the
        # steps repeated, not a constraint per step.
        inner = Q[1:T]
        planar = cp.sum(cp.multiply(self.P, _repeat_rows(T - 1, m) @ inner), axis=1)
        cons.append(residual == planar - self.p)
        clearance = cp.sum(cp.multiply(self.G, _repeat_rows(T - 1, rows) @ inner), axis=1)
        # The elastic form: every collision row may be violated at an exact L1 price, so that
        # an iterate whose linearisation has no collision-free step within the trust region
        # still moves to the least-violating one (SNOPT's elastic mode). Its planarity
        # residuals are priced the same way beyond half the allowed tilt: else the price makes
        # turning a loaded hand out of the image plane (which its linearisation underrates) the
        # cheap way out of the collision rows.
        slack = cp.Variable((T - 1) * rows, nonneg=True)
        tilt = cp.Variable((T - 1) * m, nonneg=True)
        free = TILT_FREE * self.out_of_plane
        problem = cp.Problem(
            cp.Minimize(objective + ELASTIC_PRICE * (cp.sum(slack) + cp.sum(tilt))),
            [
                *cons,
                clearance + slack >= self.h,
                residual <= free + tilt,
                residual >= -free - tilt,
            ],
        )
        return problem, x

    def data(self) -> qp.Data:
        """The canonical data of :meth:`model` at the current values, as cvxpy gives it to
        Clarabel (``Ax + s = b``, equalities first), built from the arrays."""
        return self._layout.data(self)

    def solve(self) -> str:
        """Solve at the current values (see :mod:`cogmodel.geometry.qp`): the status
        ("optimal", "infeasible", ...), with the joints (T+1, n) left in ``solution`` and the
        optimum in ``objective``."""
        out = qp.solve_data(self.data())
        self.solution = None if out.value is None else out.value.reshape(self.T + 1, self.n)
        self.objective = out.objective
        return out.status


class _Layout:
    """Where each parameter's entries go in the program's canonical data, fixed per structure.

    Rows and columns in cvxpy's order: the variables (joints x, planarity residuals, then the
    elastic slacks and tilts); the equalities (start, then per arm its end, depart and arrive
    rows, then the residuals' definitions), then the inequalities (first the slacks' and tilts'
    signs), each block of a matrix-shaped constraint column-major. The
    entries of A are listed block by block (:meth:`data` gives their values in that order)
    and put into compressed-column order by one fixed permutation.
    """

    def __init__(self, prog: Program) -> None:
        T, k, n, m, rows = prog.T, prog.k, prog.n, prog.m, prog.rows
        R = T - 1
        N = (T + 1) * n
        res = N + np.arange(R * m)  # residual columns
        slack = N + R * m + np.arange(R * rows)
        tilt = N + R * m + R * rows + np.arange(R * m)
        self.n_x = N
        self.n_vars = N + R * m + R * (rows + m)
        entries: list[tuple[np.ndarray, np.ndarray]] = []  # (row, column) per block
        row = 0

        def block(r: np.ndarray, c: np.ndarray) -> None:
            entries.append((row + r, c))

        def x_of(t: np.ndarray, j: np.ndarray) -> np.ndarray:
            return t * n + j

        # Equalities: the start, each arm's end (and waypoint) rows, the residuals.
        block(np.arange(n), x_of(0, np.arange(n)))
        row += n
        for a in range(n // 6):
            for step, on, size in (
                (T, True, 6),
                (k, prog.depart[a], 3),
                (T - k, prog.arrive[a], 3),
            ):
                if on:
                    r, c = np.divmod(np.arange(size * 6), 6)  # row-major over (row, joint)
                    block(r, x_of(step, 6 * a + c))
                    row += size
        r, c = np.divmod(np.arange(R * m * n), n)
        block(np.arange(R * m), res)
        block(r, x_of(r // m + 1, c))
        row += R * m
        self.zero = row
        block(np.arange(R * rows), slack)
        row += R * rows
        block(np.arange(R * m), tilt)
        row += R * m
        # Inequalities: limits (column-major over (step, joint)), velocities, clearances.
        t, j = np.arange((T + 1) * n) % (T + 1), np.arange((T + 1) * n) // (T + 1)
        for _ in range(2):
            block(np.arange((T + 1) * n), x_of(t, j))
            row += (T + 1) * n
        t, j = np.arange(T * n) % T, np.arange(T * n) // T
        for _ in range(2):
            block(np.arange(T * n), x_of(t + 1, j))
            block(np.arange(T * n), x_of(t, j))
            row += T * n
        r, c = np.divmod(np.arange(R * rows * n), n)
        block(r, x_of(r // max(rows, 1) + 1, c))
        block(np.arange(R * rows), slack)
        row += R * rows
        for _ in range(2):
            block(np.arange(R * m), res)
            block(np.arange(R * m), tilt)
            row += R * m
        self.nonneg = row - self.zero
        self.m_rows = row
        r = np.concatenate([e[0] for e in entries])
        c = np.concatenate([e[1] for e in entries])
        self.order = np.lexsort((r, c))  # compressed-column order
        self.indices = r[self.order]
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(c, minlength=self.n_vars))])
        # 1/2 x'Px: the smoothness form and the squared residuals; the slacks are linear.
        blocks = [2.0 * prog.smoothness, sparse.identity(R * m) * (2.0 * PLANAR_WEIGHT)]
        blocks.append(sparse.csc_matrix((R * (rows + m),) * 2))
        self.P = sparse.block_diag(blocks, format="csc")
        self.c = np.zeros(self.n_vars)
        self.c[N + R * m :] = ELASTIC_PRICE

    def data(self, prog: Program) -> qp.Data:
        T, n, m, rows = prog.T, prog.n, prog.m, prog.rows
        R = T - 1
        vals = [np.ones(n)]
        b = [prog.q0]
        for a in range(n // 6):
            for A, c in (
                (prog.end_A[a], prog.end_c[a]),
                (prog.dep_A[a], prog.dep_c[a]),
                (prog.arr_A[a], prog.arr_c[a]),
            ):
                if A is not None:
                    vals.append(A.ravel())
                    b.append(c)
        vals += [np.ones(R * m), -prog.P.ravel()]
        b.append(-prog.p)
        vals.append(-np.ones(R * (rows + m)))
        b.append(np.zeros(R * (rows + m)))
        size = (T + 1) * n
        vals += [-np.ones(size), np.ones(size)]
        b += [-prog.lo.ravel(order="F"), prog.hi.ravel(order="F")]
        vs = prog.vstep.ravel(order="F")
        vals += [np.ones(T * n), -np.ones(T * n), -np.ones(T * n), np.ones(T * n)]
        b += [vs, vs]
        vals.append(-prog.G.ravel())
        free = np.full(R * m, TILT_FREE * prog.out_of_plane)
        vals += [-np.ones(R * rows), np.ones(R * m), -np.ones(R * m)]
        vals += [-np.ones(R * m), -np.ones(R * m)]
        b += [-prog.h, free, free]
        A = sparse.csc_matrix(
            (np.concatenate(vals)[self.order], self.indices, self.indptr),
            shape=(self.m_rows, self.n_vars),
        )
        return qp.Data(
            self.P, self.c, A, np.concatenate(b), self.zero, self.nonneg, slice(0, self.n_x)
        )


@cache
def program_for(n_arms: int, rows: int, depart, arrive, settings: TrajectorySettings) -> Program:
    return Program(n_arms, rows, depart, arrive, settings)
