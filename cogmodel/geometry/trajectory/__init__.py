"""Trajectories between keyframes: convex programs (cvxpy + Clarabel) in sequence (SCP).

For one timestamp, the moving arms' joint positions over ``T`` steps are the variables. Each
iteration solves a quadratic program around the previous trajectory:

* minimise the squared joint accelerations (the start and end repeated, KOMO's prefix, so the
  motion starts and ends at rest), plus a penalty keeping a loaded hand's closing axis along
  world y, so that held blocks stay in the image plane (checked: at most ``out_of_plane`` rad);
* joint position and velocity limits; the start fixed; a trust region around the last iterate;
* forward kinematics linearised with DART's Jacobians (the skeleton's chain, evaluated for
  every step at once, see ``Robot.kinematics_along``): the hand at its keyframe pose at the end
  (position and orientation), and at a depart and an arrive waypoint (lift off / approach along
  the grasp direction) ``k`` steps from either end;
* linearised half-spaces keeping the palm and wrist spheres (``clearance`` away), and every
  corner of each held block (``tolerance`` away, so that linearisation errors stay within it),
  out of the blocks on the table and above the table, and the fingertips above the table (they
  close on a block's front and back faces, so they pass in front of and behind the blocks in
  the image plane and cannot touch them); blocks a held block touches at the start
  (or end) are exempt for the first (last) ``k`` steps, when it lifts off (sets down);
* when both hands move: the two palms at least ``separation`` apart, the blocks they hold apart,
  and each palm and wrist out of the blocks the other hand holds (``clearance`` away), each row
  linearised in both arms' joints (exempt near an end where they touch there). A palm or wrist
  that would end inside the other hand's block (the keyframes conflict) makes the segment
  infeasible at once.

Each iteration solves the program's elastic form: every collision row may be violated at an
exact L1 price, and a loaded hand's tilt beyond half the allowed one too, under a trust region
that a merit function (the elastic objective at the true kinematics) controls, as in TrajOpt: a
step that achieves less than a tenth of its predicted decrease is not taken and the region
halves; one that achieves three quarters of it widens the region. Where the hard program is
feasible the elastic one has the same optimum, so a guess that needs no violation never pays
for one; and no step hinges on the solver's verdict on a barely (in)feasible hard program. A
guess whose worst error (a violation or the end-effector's) stalls, falling by less than a
fifth in two steps taken, is left for the next. Collision rows that tie in exact arithmetic
(a face's two corners along its normal, two separating axes) are broken canonically
(``collision.TIE``), so that last-bit noise does not pick another linearisation.

Each QP solution gets a second-order correction (``scp._restore``): Gauss-Newton steps put
the waypoints and the end back on their targets, spread over the path with least squared
acceleration, so that the linearisation error of the end conditions does not cost another QP.
It stops when the true (not linearised) end-effector and waypoint errors are below
``tolerance`` (1 mm) and no constraint is violated by more than it; else, after
``max_iterations``, that initial guess has failed. The guesses (:mod:`.guesses`) are piecewise
linear in the joints through the waypoints and a via point above the obstacles; for two
loaded hands, the via points may first be moved so that the hands with their loads pass each
other, one above the other or side by side (see ``_passing_options``; an option whose moved
via points are out of reach goes without any, see ``_joint_path``); a guess whose via point
may lie on an IK branch a little farther away is tried too (see ``_VIA_DEVIATIONS``).

Effort is the best over that fixed set of starts: every distinct guess is solved (each with its
own ``max_iterations``), a feasible one is polished to the stationary point it approaches (the
same trust-region descent on the merit, steps kept feasible, until the predicted decrease is
below ``polish_tolerance`` of the merit: the first iterate within the tolerance is a point on
the way, whose effort depends on the path there), and the segment is the feasible guess of
least effort, ties within ``scp.EFFORT_TIE`` going to the guess tried first. Only when every
guess fails is the segment infeasible, with the first guess's reason. Programs are stated in
cvxpy and built once per structure (moving arms, collision rows, waypoints) as a fixed sparsity
pattern that each iteration fills from numpy (the same data cvxpy would give Clarabel); whole
segments are cached by their (hashable) inputs, with their effort and work, in the process
and, through :func:`segment_solver`, in the disk cache.

Modules: :mod:`.segment` (settings, inputs and result of a segment), :mod:`.program` (the QP
template), :mod:`.arm_path` (kinematics of an iterate), :mod:`.contacts` (what touches what at
the ends), :mod:`.constraints` (collision rows and violations), :mod:`.guesses` (initial
guesses) and :mod:`.scp` (the SCP loop and :func:`solve_segment`).
"""

from cogmodel.geometry.trajectory.scp import segment_solver, solve_segment
from cogmodel.geometry.trajectory.segment import ArmMotion, Segment, SegmentSpec, TrajectorySettings

__all__ = [
    "ArmMotion",
    "Segment",
    "SegmentSpec",
    "TrajectorySettings",
    "segment_solver",
    "solve_segment",
]
