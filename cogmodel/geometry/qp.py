"""Solving a QP's canonical data with Clarabel: cvxpy's conic form (:class:`Data`), reduced,
solved anew.

The data come either from cvxpy (:func:`problem_data`: ``Problem.get_problem_data`` applies the
current Parameter values to the canonical form it built once, DPP) or, for the trajectory
programs, straight from numpy into the same rows and columns
(:meth:`~cogmodel.geometry.trajectory.program.Program.data`, checked against cvxpy's). Two
things are left out of the usual ``Problem.solve``:

* cvxpy's mapping of every primal and dual value back onto its expressions (2 ms of a 14 ms
  trajectory solve): the caller reads one variable's value;
* the parts of the program that cannot matter (:func:`reduce`): explicit zeros (the dense
  Jacobian rows are half zeros), rows without coefficients, variables that an equality fixes
  (the path's start; the planarity residuals of an arm without a load) and variables that
  then only bound themselves (the elastic slack of a void collision row, the tilt of an
  empty hand), which would otherwise go through every interior-point iteration, whose cost
  grows with the program's rows and columns (an empty arm's planarity terms were a fifth).

A new Clarabel solver each time: a reused one keeps the equilibration of its first data, which
made results depend on the order plans were solved in (reports must not).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import clarabel
import numpy as np
from scipy import sparse

if TYPE_CHECKING:
    import cvxpy as cp

#: Clarabel converges to a 1e-13 duality gap and 1e-9 feasibility: the SCP's accept/reject decisions
#: and the polishing's stationary point should not depend on how accurately a program happened to be
#: solved. The gap is tighter than feasibility because Clarabel divides it by max(1, |objective|),
#: and the trajectory programs' objectives are far below 1 (about 0.005 for a loaded two-arm
#: segment): a 1e-9 gap was then an absolute 1e-9, coarser than the decrease the polishing's
#: stopping test resolves (1e-7 of the merit), and the interior-point slack it left on near-active
#: collision rows let polishing creep (every step in one direction) until its cap of programs: 17 of
#: 461 polishing runs on 300 segments of problem 26 did; at 1e-13, 2, with 0.88 of the programs, the
#: same verdicts and efforts within 0.4 % (problem 11's two-hand plan: 6 polishing programs instead
#: of 40); over a full cold prediction (34 problems x 14 variants, about 71,400 programs) every
#: status was Solved or PrimalInfeasible, as before. (On problem 7 the looser 1e-6 also kept every
#: segment's effort within 1.2e-7 across BLAS kernels once collision rows broke ties canonically,
#: see ``collision.TIE``.) Without iterative refinement of its KKT solves (on by default): the
#: stopping test is on the residuals of the data themselves, which refinement does not loosen or
#: tighten, and it was a third of Clarabel's time. Measured on 102 programs of problem 7 and 300
#: segments of problem 26: the same statuses and segment verdicts, solutions within 5e-6 rad of the
#: refined ones (two exact formulations of one program, see :func:`reduce`, differ by up to 8e-5 rad
#: at this tolerance) and efforts within 1.7e-4.
CLARABEL_SETTINGS = {
    "tol_gap_abs": 1e-13,
    "tol_gap_rel": 1e-13,
    "tol_feas": 1e-9,
    "iterative_refinement_enable": False,
}


#: Clarabel's statuses by cvxpy's names (its ``CLARABEL.STATUS_MAP``, which a test compares):
#: written out so that the solving processes need not import cvxpy (2 s each).
STATUS = {
    "Solved": "optimal",
    "PrimalInfeasible": "infeasible",
    "DualInfeasible": "unbounded",
    "AlmostSolved": "optimal_inaccurate",
    "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "AlmostDualInfeasible": "unbounded_inaccurate",
    "MaxIterations": "user_limit",
    "MaxTime": "user_limit",
    "NumericalError": "solver_error",
    "InsufficientProgress": "solver_error",
    "Unsolved": "solver_error",
}
_SOLVED = ("optimal", "optimal_inaccurate")


@dataclass(frozen=True)
class Reduced:
    """A conic program ``min 1/2 x'Px + c'x + offset  s.t.  Ax + s = b``, s in ``zero``
    equalities then ``nonneg`` inequalities, with the columns of the original it keeps, the
    columns it fixed and their values (the others are 0)."""

    P: sparse.csc_matrix
    c: np.ndarray
    A: sparse.csc_matrix
    b: np.ndarray
    zero: int
    nonneg: int
    columns: np.ndarray
    fixed: np.ndarray
    values: np.ndarray
    offset: float = 0.0

    def expand(self, x: np.ndarray, n: int) -> np.ndarray:
        """The original program's variables (n,) from a solution ``x`` of this one."""
        out = np.zeros(n)
        out[self.columns] = x
        out[self.fixed] = self.values
        return out


def reduce(
    P: sparse.spmatrix, c: np.ndarray, A: sparse.spmatrix, b: np.ndarray, zero: int, nonneg: int
) -> Reduced:
    """Drop what cannot change the optimum of ``min 1/2 x'Px + c'x, Ax + s = b, s in
    {0}^zero x R+^nonneg`` (any further rows, other cones, are kept as they are; ``P``
    symmetric, both triangles):

    * a variable that an equality row fixes alone (x_j = b_i / a_ij) is substituted: the start
      of a trajectory, and the planarity residuals of an arm without a load (their rows are
      zero), whose elastic tilts then bound only themselves;
    * a variable x_j that appears in no quadratic term, has c_j >= 0, and whose every row is
      an inequality on x_j alone that x_j = 0 satisfies (b >= 0), one of them x_j >= 0: its
      optimum is 0 whatever the other variables do;
    * inequality rows left without coefficients and satisfied (b >= 0).
    """
    A = sparse.csc_matrix(A)
    A.eliminate_zeros()
    m, n = A.shape
    rows = A.indices
    cols = np.repeat(np.arange(n), np.diff(A.indptr))
    # Substitution: the first equality row with a single coefficient in a column fixes it.
    single = np.flatnonzero((rows < zero) & (np.bincount(rows, minlength=m)[rows] == 1))
    fixed, first = np.unique(cols[single], return_index=True)
    fixing = rows[single[first]]
    values = b[fixing] / A.data[single[first]]
    P = sparse.csc_matrix(P)
    P.eliminate_zeros()
    offset = 0.0
    if len(fixed):
        x = np.zeros(n)
        x[fixed] = values
        b = b - A @ x
        b[fixing] = 0.0  # their rows go (exactly satisfied, whatever the rounding above)
        Px = P @ x
        # Exactly rounded sums (no BLAS dot, whose kernels round differently across CPUs).
        offset = 0.5 * math.fsum(values * Px[fixed]) + math.fsum(values * c[fixed])
        c = c + Px
    free = np.ones(n, dtype=bool)
    free[fixed] = False
    present = free[cols]
    rows, cols, data = rows[present], cols[present], A.data[present]
    row_count = np.bincount(rows, minlength=m)
    inequality = (rows >= zero) & (rows < zero + nonneg)
    alone = inequality & (row_count[rows] == 1) & (b[rows] >= 0)
    blocked = np.bincount(cols[~alone], minlength=n) > 0
    bounded = np.bincount(cols[alone & (data < 0) & (b[rows] == 0)], minlength=n) > 0
    quadratic = np.diff(P.indptr) > 0  # a column of P, or (below) a row of it
    quadratic[P.indices] = True
    idle = bounded & ~blocked & ~quadratic & (c >= 0)
    columns = np.flatnonzero(free & ~idle)
    A = A[:, columns]
    index = np.arange(m)
    empty = np.bincount(A.indices, minlength=m) == 0
    dropped = empty & (index >= zero) & (index < zero + nonneg) & (b >= 0)
    dropped[fixing] = True
    keep = np.flatnonzero(~dropped)
    return Reduced(
        P[columns][:, columns].tocsc(),
        c[columns],
        A[keep].tocsc(),
        b[keep],
        zero - int(dropped[:zero].sum()),
        nonneg - int(dropped[zero : zero + nonneg].sum()),
        columns,
        fixed,
        values,
        offset,
    )


@dataclass(frozen=True)
class Solution:
    """cvxpy's name of the status ("optimal", "infeasible", ...; "solver error: ..." when
    Clarabel fails), the variable's value (None unless solved) and the optimum."""

    status: str
    value: np.ndarray | None = None
    objective: float = np.inf


@dataclass(frozen=True)
class Data:
    """A conic program as cvxpy hands it to Clarabel: ``min 1/2 x'Px + c'x + offset  s.t.
    Ax + s = b``, s in ``zero`` equalities then ``nonneg`` inequalities; ``read``: the columns
    of the variable the caller wants back."""

    P: sparse.spmatrix
    c: np.ndarray
    A: sparse.spmatrix
    b: np.ndarray
    zero: int
    nonneg: int
    read: slice
    offset: float = 0.0


def problem_data(problem: cp.Problem, variable: cp.Variable) -> Data:
    """cvxpy's canonical data of ``problem`` at its current Parameter values."""
    import cvxpy as cp
    from cvxpy.reductions.solvers.conic_solvers.conic_solver import ConicSolver

    data, _, inverse = problem.get_problem_data(cp.CLARABEL)
    dims = data[ConicSolver.DIMS]
    if dims.soc or dims.psd or dims.exp or dims.p3d:
        raise ValueError("only equality and inequality rows are supported")
    start = data[cp.settings.PARAM_PROB].var_id_to_col[variable.id]
    return Data(
        data[cp.settings.P],
        data[cp.settings.C],
        data[cp.settings.A],
        data[cp.settings.B],
        dims.zero,
        dims.nonneg,
        slice(start, start + variable.size),
        inverse[-1][cp.settings.OFFSET],
    )


def solve(problem: cp.Problem, variable: cp.Variable) -> Solution:
    """Solve ``problem`` at its current Parameter values with Clarabel; ``variable``'s value."""
    out = solve_data(problem_data(problem, variable))
    if out.value is None:
        return out
    return Solution(out.status, out.value.reshape(variable.shape, order="F"), out.objective)


def solve_data(data: Data) -> Solution:
    """Solve a program's canonical data with Clarabel, reduced first (:func:`reduce`)."""
    red = reduce(data.P, data.c, data.A, data.b, data.zero, data.nonneg)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for key, value in CLARABEL_SETTINGS.items():
        setattr(settings, key, value)
    cones = [clarabel.ZeroConeT(red.zero)] if red.zero else []
    cones += [clarabel.NonnegativeConeT(red.nonneg)] if red.nonneg else []
    try:
        result = clarabel.DefaultSolver(
            sparse.triu(red.P).tocsc(), red.c, red.A, red.b, cones, settings
        ).solve()
    except Exception as exc:  # Clarabel rejects data it cannot use (NaN, say)
        return Solution(f"solver error: {exc}")
    status = STATUS.get(str(result.status), "solver_error")
    if status == "solver_error":
        return Solution(f"solver error: Clarabel {result.status}")
    if status not in _SOLVED:
        return Solution(status)
    x = red.expand(np.asarray(result.x), len(data.c))
    return Solution(status, x[data.read], result.obj_val + red.offset + data.offset)
