"""Sequential convex programming of a segment: the loop over initial guesses, linearisation,
merit and trust region, and the second-order correction of each QP solution."""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import cache, lru_cache

import numpy as np

from cogmodel.cache import Cache, code_fingerprint, content_key
from cogmodel.geometry.effort import trajectory_effort
from cogmodel.geometry.frames import compose, planar_hand
from cogmodel.geometry.robot import ARMS, robot
from cogmodel.geometry.trajectory.arm_path import EndPoses, Iterate, end_errors
from cogmodel.geometry.trajectory.constraints import assemble, collision_rows, violations
from cogmodel.geometry.trajectory.contacts import CollisionSet, collision_set
from cogmodel.geometry.trajectory.guesses import initial_guesses
from cogmodel.geometry.trajectory.program import (
    ELASTIC_PRICE,
    PLANAR_WEIGHT,
    TILT_FREE,
    Program,
    max_steps,
    program_for,
    smoothness,
)
from cogmodel.geometry.trajectory.segment import ArmMotion, Segment, SegmentSpec, TrajectorySettings
from cogmodel.scene import Pose

#: Two feasible guesses whose efforts differ by less than this share of the lower are a tie,
#: won by the guess tried first: a canonical rule, so that last-bit noise in two near-equal
#: local optima does not decide which trajectory is kept (their efforts agree within it).
EFFORT_TIE = 1e-3


@lru_cache(maxsize=8192)
def solve_segment(spec: SegmentSpec) -> Segment:
    """Solve one segment (cached by content: plans sharing a prefix share its segments).

    Every distinct initial guess (:func:`initial_guesses`, in its order) is solved, each with
    its own ``max_iterations`` and, once feasible, polished to a local optimum (see
    :func:`_polish`); the segment is the feasible one of least effort, ties (within
    :data:`EFFORT_TIE`) to the guess tried first. So its effort is the best over a fixed set of
    starts, each converged, and not the first guess that happened to reach the tolerance: a
    value that does not move with last-bit differences of the linear algebra. With no feasible
    guess, the first guess's failure is the recorded reason."""
    t0 = time.perf_counter()
    st = spec.settings
    rob = robot()
    collisions, overlap = collision_set(spec)
    if overlap:
        Q = np.tile(np.array(spec.q_start), (st.steps + 1, 1))
        return _segment(spec, Q, False, overlap, 0, time.perf_counter() - t0)
    prog = program_for(
        len(spec.arms),
        collision_rows(spec, collisions),
        tuple(am.depart is not None for am in spec.arms),
        tuple(am.arrive is not None for am in spec.arms),
        st,
    )
    dofs = np.concatenate([rob.arm_dofs(am.arm) for am in spec.arms])
    prog.q0 = np.array(spec.q_start)[dofs]
    prog.limits = (rob.lower[dofs], rob.upper[dofs])
    first, guesses = None, []
    best: tuple[float, np.ndarray, int] | None = None  # effort, joints, iterations to feasible
    for Q0 in initial_guesses(spec, collisions):
        if any(np.array_equal(Q0, g) for g in guesses):
            continue
        guesses.append(Q0)
        ok, reason, Q, it = _scp(spec, prog, Q0, dofs, collisions, st.max_iterations)
        if not ok:
            first = first or (reason, Q, it)
            continue
        Q, effort = _polish(spec, prog, Q, dofs, collisions)
        if best is None or effort < best[0] * (1 - EFFORT_TIE):
            best = (effort, Q, it)
    if best is not None:
        return _segment(spec, best[1], True, "", best[2], time.perf_counter() - t0)
    reason, Q, it = first
    return _segment(spec, Q, False, reason, it, time.perf_counter() - t0)


def segment_solver(store: Cache) -> Callable[[SegmentSpec], Segment]:
    """:func:`solve_segment` through the disk cache ``store``, keyed by the segment's content and
    the geometry's code only: processes share the segments they solve (a problem's tasks on
    different workers meet segments that plans reaching one state by different move orders
    share), and so do runs whose physics or plan sets differ (the specification curve's
    thresholds and Fix rules), while a change to the geometry starts afresh."""
    code = code_fingerprint("cogmodel.geometry", "cogmodel.scene")

    def solve(spec: SegmentSpec) -> Segment:
        key = content_key("segment", spec, code)
        return store.get_or_compute_key(key, lambda: solve_segment(spec))

    return solve


def _effort(spec: SegmentSpec, Q: np.ndarray) -> float:
    """The effort (J s) of the joint path ``Q`` with the blocks its hands hold."""
    hands = {am.arm: _hand_poses(Q, am.arm) for am in spec.arms}
    return trajectory_effort(Q, spec.settings.dt, _held(spec, hands))[0]


def _hand_poses(Q: np.ndarray, arm: str) -> np.ndarray:
    """(T+1, 3): the arm's planar hand pose (x, z, phi) at every step."""
    positions, rotations, _, _ = robot().kinematics_along(Q, arm)
    poses = [planar_hand(p, r) for p, r in zip(positions, rotations, strict=True)]
    return np.array([(p.x, p.z, p.angle) for p in poses])


def _held(spec: SegmentSpec, hands: dict[str, np.ndarray]) -> dict:
    """Every held block with its poses (T+1, 3), carried by its hand's poses ``hands``."""
    return {
        block.name: (block, np.array([(p.x, p.z, p.angle) for p in poses]))
        for am in spec.arms
        for block, rel in am.held
        for poses in [[compose(Pose(*hp), rel) for hp in hands[am.arm]]]
    }


def _polish(spec, prog, Qfull, dofs, collisions: CollisionSet) -> tuple[np.ndarray, float]:
    """Go on from a feasible iterate to the local optimum it approaches: the SCP stops at the
    first iterate within the tolerance, a point on the way whose effort depends on the path
    there (and so on last-bit noise). Polishing is a trust-region descent on the merit (the
    elastic objective at the true kinematics, an exact penalty), as in the elastic phase of
    :func:`_scp`: a step is taken only if it stays feasible and achieves ``_ACCEPT`` of the
    decrease its program predicted. It ends at a stationary point, when the predicted decrease
    is below ``settings.polish_tolerance`` of the merit, or when the region falls below
    ``_SMALLEST_REGION`` or after ``settings.polish_iterations`` programs. Returns the last
    feasible iterate and its effort."""
    st = spec.settings
    rows = _linearise(spec, prog, Iterate(spec, Qfull, collisions.obstacles), collisions)
    merit, region = _merit(prog, Qfull[:, dofs], rows), st.trust_region
    for _ in range(st.polish_iterations):
        taken = False
        if _solve_within(prog, Qfull[:, dofs], region) in _SOLVED:
            predicted = merit - prog.objective
            if predicted <= st.polish_tolerance * merit:
                break
            trial, trial_it = _step(spec, prog, Qfull, dofs, collisions)
            err, _ = end_errors(spec, trial_it.arms)
            viol, _ = violations(spec, trial_it, collisions)
            if err < st.tolerance and viol < st.tolerance:
                trial_merit, trial_rows = _true_merit(spec, prog, trial, trial_it, dofs, collisions)
                taken = merit - trial_merit >= _ACCEPT * predicted
        if not taken:
            region *= _SHRINK
            if region < _SMALLEST_REGION:
                break
            continue
        if merit - trial_merit > _EXPAND * predicted:
            region = min(region * _GROW, st.trust_region)
        Qfull, merit = trial, trial_merit
        _linearise(spec, prog, trial_it, collisions, trial_rows)
    return Qfull, _effort(spec, Qfull)


_SOLVED = ("optimal", "optimal_inaccurate")


def _solve_within(prog: Program, qbar: np.ndarray, region: float) -> str:
    """Solve the program within the trust region ``region`` (rad) around ``qbar``: its status."""
    prog.lo = np.maximum(prog.limits[0], qbar - region)
    prog.hi = np.minimum(prog.limits[1], qbar + region)
    return prog.solve()


def _step(spec, prog: Program, Qfull, dofs, collisions: CollisionSet) -> tuple[np.ndarray, Iterate]:
    """The program's solution as the next trial iterate (corrected, see :func:`_restore`)."""
    trial = Qfull.copy()
    trial[:, dofs] = prog.solution
    trial = _restore(spec, trial, prog.limits, dofs)
    return trial, Iterate(spec, trial, collisions.obstacles)


def _true_merit(spec, prog: Program, trial, trial_it: Iterate, dofs, collisions) -> tuple:
    """The trial's merit at its true kinematics, and its linearised rows (reused if taken)."""
    rows = assemble(spec, trial_it, collisions, prog.rows)
    return _merit(prog, trial[:, dofs], rows), rows


def _linearise(
    spec, prog: Program, it: Iterate, collisions: CollisionSet, rows: tuple | None = None
) -> tuple:
    """Set the program's parameters to the linearisation around the iterate; return its
    collision and planarity rows (G, h, P, p), whose values at the iterate are exact (``rows``:
    those rows if already assembled)."""
    st = spec.settings
    T, k = st.steps, st.waypoint_steps
    _, terms = end_errors(spec, it.arms)
    for a, (path, (e_end, dep, arr)) in enumerate(zip(it.arms, terms, strict=True)):
        A = np.vstack([path.ja[T], path.jl[T]])
        prog.end_A[a] = A
        prog.end_c[a] = A @ path.qa[T] + e_end
        if dep is not None:
            prog.dep_A[a] = path.jl[k]
            prog.dep_c[a] = path.jl[k] @ path.qa[k] + dep
        if arr is not None:
            prog.arr_A[a] = path.jl[T - k]
            prog.arr_c[a] = path.jl[T - k] @ path.qa[T - k] + arr
    G, h, P, p = rows or assemble(spec, it, collisions, prog.rows)
    prog.G = G.reshape(-1, G.shape[2])
    prog.h = h.reshape(-1)
    prog.P = P.reshape(-1, P.shape[2])
    prog.p = p.reshape(-1)
    return G, h, P, p


def _merit(prog: Program, qa: np.ndarray, rows: tuple) -> float:
    """The elastic program's objective with the true (not linearised) collision and planarity
    values of the iterate ``qa`` (T+1, n), read from its own linearisation ``rows``."""
    G, h, P, p = rows
    inner = qa[1:-1]
    x = qa.reshape(-1)
    violation = np.maximum(0.0, h - np.einsum("trn,tn->tr", G, inner)).sum()
    residual = np.einsum("tmn,tn->tm", P, inner) - p
    tilt = np.maximum(0.0, np.abs(residual) - TILT_FREE * prog.out_of_plane).sum()
    return float(
        x @ (prog.smoothness @ x)
        + PLANAR_WEIGHT * np.sum(residual**2)
        + ELASTIC_PRICE * (violation + tilt)
    )


#: Trust-region control of the elastic phase: a step is taken if it achieves at least
#: ``_ACCEPT`` of the decrease of the merit that its program predicted (else the region shrinks
#: by ``_SHRINK`` and the program is solved again); one achieving ``_EXPAND`` of it grows the
#: region by ``_GROW``, up to the settings' trust region. A guess stalls (see ``_scp``) when its
#: worst error after ``_STALL`` steps taken is more than ``_STALL_RATIO`` of what it was.
_ACCEPT, _EXPAND = 0.1, 0.75
_SHRINK, _GROW = 0.5, 1.5
_SMALLEST_REGION = 0.01  # rad
_STALL, _STALL_RATIO = 2, 0.8
#: An elastic program infeasible within the trust region (it keeps the joint and velocity
#: limits hard) is solved again with the region widened ``_WIDENINGS`` times by ``_WIDEN``.
_WIDENINGS, _WIDEN = 2, 3


def _scp(spec, prog, Qfull, dofs, collisions: CollisionSet, max_iterations: int):
    """Sequential convex programming from the guess ``Qfull``: (ok, reason, Q, iterations).

    Every iteration solves the elastic program under a trust region controlled by the merit
    (TrajOpt's scheme): a step that fails to decrease the true merit is not taken. The elastic
    program is feasible wherever the hard one is, with the same optimum (its price is exact),
    so no step depends on where the solver draws the line between a barely feasible and a
    barely infeasible hard program (which moved with the BLAS kernel)."""
    st = spec.settings
    reason = "not converged"
    it = Iterate(spec, Qfull, collisions.obstacles)
    rows = _linearise(spec, prog, it, collisions)
    merit, region = _merit(prog, Qfull[:, dofs], rows), st.trust_region
    history: list[float] = []  # worst errors after the steps taken
    for iteration in range(1, max_iterations + 1):
        qbar = Qfull[:, dofs]
        # A guess far from feasible in what the elastic program keeps hard (e.g. too fast for
        # the velocity limits) may need a wider trust region: widened up to twice.
        for widen in range(_WIDENINGS + 1):
            status = _solve_within(prog, qbar, region * _WIDEN**widen)
            if status in _SOLVED:
                break
        if status not in _SOLVED:
            reason = f"trajectory program {status} at iteration {iteration}"
            break
        trial, trial_it = _step(spec, prog, Qfull, dofs, collisions)
        predicted = merit - prog.objective
        trial_merit, trial_rows = _true_merit(spec, prog, trial, trial_it, dofs, collisions)
        if merit - trial_merit < _ACCEPT * predicted:
            region *= _SHRINK
            reason = f"not converged: no step decreases the merit after {iteration} iterations"
            if region < _SMALLEST_REGION:
                break
            continue
        if merit - trial_merit > _EXPAND * predicted:
            region = min(region * _GROW, st.trust_region)
        merit = trial_merit
        Qfull, it = trial, trial_it
        err, _ = end_errors(spec, it.arms)
        viol, what = violations(spec, it, collisions)
        if err < st.tolerance and viol < st.tolerance:
            return True, "", Qfull, iteration
        reason = f"not converged after {iteration} iterations: " + (
            f"end-effector error {err * 1000:.1f} mm" if err >= st.tolerance else what
        )
        # A guess stuck in a local minimum (a palm held inside a block, say) is left for the
        # next one: its worst error (a violation or the end-effector's) fell by less than a
        # fifth in _STALL steps.
        worst = max(err, viol)
        history.append(worst)
        if len(history) > _STALL and worst > _STALL_RATIO * history[-1 - _STALL]:
            reason += f" (stalled after {iteration} iterations)"
            break
        _linearise(spec, prog, it, collisions, trial_rows)
    return False, reason, Qfull, iteration


def _pinned_steps(am: ArmMotion, st: TrajectorySettings) -> tuple[int, ...]:
    """Steps whose hand position the end conditions fix: the waypoints and the end."""
    T, k = st.steps, st.waypoint_steps
    return tuple(
        t for t, on in ((k, am.depart is not None), (T - k, am.arrive is not None), (T, True)) if on
    )


@cache
def _spread(T: int, pinned: tuple[int, ...]) -> np.ndarray:
    """(T+1, len(pinned)): the joint path change of least squared acceleration that is zero at
    the start and one at a single pinned step (zero at the others), per pinned step."""
    S = smoothness(T, 1).toarray()
    fixed = [0, *pinned]
    free = [t for t in range(T + 1) if t not in fixed]
    W = np.zeros((T + 1, len(pinned)))
    W[list(pinned), range(len(pinned))] = 1.0
    W[free] = -np.linalg.solve(S[np.ix_(free, free)], S[np.ix_(free, list(pinned))])
    return W


#: Gauss-Newton rounds of the correction below; one or two reach the IK tolerance.
_RESTORE_ROUNDS = 3
#: The correction stops once the end errors are this many times below the tolerance.
_RESTORE_FINER = 10
#: Slack (rad, and relative for velocities) of the limits that a corrected path must respect,
#: so that a path at a limit is not rejected for a rounding error.
_LIMIT_SLACK = 1e-9


def _restore(spec: SegmentSpec, Q: np.ndarray, limits, dofs: np.ndarray) -> np.ndarray:
    """A second-order correction of a QP solution: the linearised end conditions leave errors of
    the order of the step squared (a millimetre or two at the waypoints), which would cost
    another QP. Each round moves every arm's pinned steps by the Gauss-Newton step onto their
    targets and spreads that change over the path with least squared acceleration (zero at the
    start). Kept only if it lowers the error and respects the joint and velocity limits."""
    st = spec.settings
    T = st.steps
    pinned = [_pinned_steps(am, st) for am in spec.arms]
    ends = [EndPoses(am, Q, (0, *ps)) for am, ps in zip(spec.arms, pinned, strict=True)]
    err, terms = end_errors(spec, ends)
    out = Q
    for _ in range(_RESTORE_ROUNDS):
        if err < st.tolerance / _RESTORE_FINER:
            break
        trial = out.copy()
        for am, ps, path, (e_end, dep, arr) in zip(spec.arms, pinned, ends, terms, strict=True):
            rows = []
            for t in ps:
                if t == T:
                    rows.append(np.linalg.lstsq(np.vstack([path.ja[T], path.jl[T]]), e_end)[0])
                else:  # a waypoint: the depart one k steps in, or the arrive one
                    waypoint = dep if t == st.waypoint_steps and dep is not None else arr
                    rows.append(np.linalg.pinv(path.jl[t]) @ waypoint)
            trial[:, robot().arm_dofs(am.arm)] += _spread(T, ps) @ np.array(rows)
        trial_ends = [
            EndPoses(am, trial, (0, *ps)) for am, ps in zip(spec.arms, pinned, strict=True)
        ]
        trial_err, trial_terms = end_errors(spec, trial_ends)
        if trial_err >= err:
            break
        out, ends, err, terms = trial, trial_ends, trial_err, trial_terms
    if out is Q:
        return Q
    qa = out[:, dofs]
    vmax = max_steps(len(spec.arms), st)
    within = np.all(qa >= limits[0] - _LIMIT_SLACK) and np.all(qa <= limits[1] + _LIMIT_SLACK)
    if not within or np.any(np.abs(np.diff(qa, axis=0)) > vmax * (1 + _LIMIT_SLACK)):
        return Q
    return out


def _segment(spec, Q, ok, reason, iterations, seconds) -> Segment:
    hands = {arm: _hand_poses(Q, arm) for arm in ARMS}
    held = _held(spec, hands)
    Q.setflags(write=False)
    effort = work = 0.0
    if ok:
        effort, work = trajectory_effort(Q, spec.settings.dt, held)
    blocks = {name: poses for name, (_, poses) in held.items()}
    return Segment(ok, reason, Q, hands, blocks, iterations, seconds, effort, work)
