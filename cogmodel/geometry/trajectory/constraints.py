"""Collision and planarity rows of the program, linearised at an iterate, and the true
violations of the constraints they stand for."""

from __future__ import annotations

import numpy as np

from cogmodel.geometry.collision import first_max, nearest_first
from cogmodel.geometry.trajectory.arm_path import Iterate, probe_offsets, skew
from cogmodel.geometry.trajectory.contacts import CollisionSet
from cogmodel.geometry.trajectory.segment import SegmentSpec, TrajectorySettings

_ACTIVATION = 0.05  # m: obstacles farther than this from a probe get no constraint row
_NEAREST = 2  # obstacles constrained per probe and step
#: Bound of a void collision row (0 >= -1, with its elastic slack: dropped before Clarabel sees
#: the program, see :func:`cogmodel.geometry.qp.reduce`).
_VOID = -1.0
#: Floor (m) of the palms' distance where it normalises their separating direction: keeps the
#: direction finite where the palms coincide.
_LEAST_DISTANCE = 1e-9


def _rows_per_arm(n_held: int, n_obstacles: int) -> int:
    """Collision rows per step of one moving arm: the palm and wrist each against the nearest
    obstacles (at most ``_NEAREST``) and the table; the fingertips against the table; each
    held block's 4 corners against the nearest obstacles and the table. Only obstacles that
    exist get rows: two loaded hands leave one block on the table, so rows for a second would
    always be void (a quarter of that program's rows)."""
    nearest = min(n_obstacles, _NEAREST)
    return 2 * (nearest + 1) + 1 + 4 * n_held * (nearest + 1)


def collision_rows(spec: SegmentSpec, collisions: CollisionSet) -> int:
    """Collision rows per step of the segment's program, in :func:`assemble`'s order: each
    moving arm's, 4 per pair of held blocks, one per palm or wrist against the other hand's
    blocks, and the palm separation."""
    return (
        sum(_rows_per_arm(len(am.held), len(collisions.obstacles)) for am in spec.arms)
        + 4 * len(collisions.pairs)
        + len(collisions.cross)
        + 1
    )


class _Rows:
    """The collision rows of steps ``ts`` (1..T-1), G (T-1, rows, n) and h (T-1, rows), void
    until filled: each kind of row below fills the next ones in order (``take``)."""

    def __init__(self, ts: np.ndarray, rows: int, n: int) -> None:
        self.ts = ts
        self.G = np.zeros((len(ts), rows, n))
        self.h = np.full((len(ts), rows), _VOID)
        self.r = 0

    def take(self) -> int:
        """The index of the next row to fill."""
        self.r += 1
        return self.r - 1

    def linear(
        self,
        jac: np.ndarray,
        normal: np.ndarray,
        gap: np.ndarray,
        margin: float,
        qa: np.ndarray,
        sl: slice,
        active: np.ndarray,
    ) -> None:
        """The next row: normal . (J dq) >= margin - gap, where active (else a void row)."""
        r = self.take()
        nj = np.einsum("ti,tic->tc", normal, jac)
        self.G[:, r, sl] = np.where(active[:, None], nj, 0.0)
        self.h[:, r] = np.where(active, margin - gap + np.einsum("tc,tc->t", nj, qa), _VOID)


def assemble(spec, it: Iterate, collisions: CollisionSet, rows: int):
    """Collision and planarity rows of steps 1..T-1, linearised at the iterate: G (T-1, rows, n),
    h (T-1, rows), P (T-1, 2 arms, n), p (T-1, 2 arms)."""
    st = spec.settings
    n_arms = len(spec.arms)
    n = 6 * n_arms
    ts = np.arange(1, st.steps)
    out = _Rows(ts, rows, n)
    P = np.zeros((len(ts), 2 * n_arms, n))
    pv = np.zeros((len(ts), 2 * n_arms))
    for a, (am, path) in enumerate(zip(spec.arms, it.arms, strict=True)):
        _probe_rows(out, st, it, a)
        for b in range(len(path.corners)):
            _held_rows(out, st, it, a, b, collisions.skips[a][b][ts])
        # Planarity of a loaded hand: the closing axis y_h stays on world y, so the held
        # blocks stay in the image plane; linearised via d(y_h) = omega x y_h.
        if am.held:
            y_h = path.rot[ts, :, 1]
            jw = -np.einsum("tij,tjc->tic", skew(y_h), path.ja[ts])[:, [0, 2]]
            P[:, 2 * a : 2 * a + 2, 6 * a : 6 * a + 6] = jw
            pv[:, 2 * a : 2 * a + 2] = np.einsum("tic,tc->ti", jw, path.qa[ts]) - y_h[:, [0, 2]]
    _pair_rows(out, st, it, collisions.pairs)
    _cross_rows(out, st, it, collisions.cross)
    _separation_row(out, st, it)
    assert out.r == rows, (out.r, rows)
    return out.G, out.h, P, pv


def _probe_rows(out: _Rows, st: TrajectorySettings, it: Iterate, a: int) -> None:
    """Arm ``a``'s palm and wrist out of the nearest obstacles and above the table, and its
    fingertips above the table."""
    ts, path = out.ts, it.arms[a]
    nt, sl, qa = len(ts), slice(6 * a, 6 * a + 6), path.qa[ts]
    for i, (_, radius) in enumerate(probe_offsets()):
        j2 = path.probe_j[ts, i][:, [0, 2]]
        if len(it.rects):
            gaps = it.probe_gaps[a][ts, i]
            normals = it.probe_normals[a][ts, i]
            order = nearest_first(gaps)[:, :_NEAREST]
            for slot in range(order.shape[1]):
                ob = order[:, slot]
                gap = gaps[np.arange(nt), ob]
                out.linear(
                    j2, normals[np.arange(nt), ob], gap, st.clearance, qa, sl, gap < _ACTIVATION
                )
        # Above the table: z - J_z dq >= radius + clearance.
        r = out.take()
        c_z = path.probes[ts, i, 2]
        out.G[:, r, sl] = j2[:, 1]
        out.h[:, r] = radius + st.clearance - c_z + np.einsum("tc,tc->t", j2[:, 1], qa)
    # The fingertips (at the grasp centre, either side of the image plane, so they pass the
    # blocks in front and behind) stay above the table top: z + J_z dq >= 0.
    r = out.take()
    tips_z = path.jl[ts, 2]
    out.G[:, r, sl] = tips_z
    out.h[:, r] = -path.p[ts, 2] + np.einsum("tc,tc->t", tips_z, qa)


def _held_rows(
    out: _Rows, st: TrajectorySettings, it: Iterate, a: int, b: int, skip: np.ndarray
) -> None:
    """The corners of arm ``a``'s held block ``b`` out of the nearest obstacles and above the
    table, except where ``skip`` (T-1, M + 1) exempts them."""
    ts, path = out.ts, it.arms[a]
    nt, m, sl, qa = len(ts), len(it.rects), slice(6 * a, 6 * a + 6), path.qa[ts]
    corners, cj = path.corners[b][ts], path.corner_j[b][ts]
    gaps = np.where(skip[:, :m], np.inf, it.held_gaps[a][b][ts])
    normals = it.held_normals[a][b][ts]
    order = nearest_first(gaps)[:, :_NEAREST]
    for slot in range(order.shape[1]):
        ob = order[:, slot]
        gap = gaps[np.arange(nt), ob]
        normal = normals[np.arange(nt), ob]
        support = np.einsum("tcj,tj->tc", it.rects[ob], normal).max(axis=1)
        for c in range(4):
            # normal . corner >= support + tolerance, linearised.
            out.linear(
                cj[:, c],
                normal,
                np.einsum("tj,tj->t", normal, corners[:, c]) - support,
                st.tolerance,
                qa,
                sl,
                gap < _ACTIVATION,
            )
    on_table = ~skip[:, m]
    for c in range(4):
        out.linear(cj[:, c], np.tile([0.0, 1.0], (nt, 1)), corners[:, c, 1], 0.0, qa, sl, on_table)


def _pair_rows(out: _Rows, st: TrajectorySettings, it: Iterate, pairs: dict) -> None:
    """Blocks held by the two moving hands stay apart (unless they touch at that end)."""
    if not pairs:
        return
    ts = out.ts
    nt = len(ts)
    flat = [(6 * a, path, b) for a, path in enumerate(it.arms) for b in range(len(path.corners))]
    for (i, j), touch in pairs.items():
        (o0, p0, b0), (o1, p1, b1) = flat[i], flat[j]
        s0, s1 = slice(o0, o0 + 6), slice(o1, o1 + 6)
        gap, nrm = it.pair_clearance((i, j))
        gap, nrm = gap[ts], nrm[ts]
        active = (gap < _ACTIVATION) & ~_exempt_near_touch(touch, ts, st)
        cb, jb = p1.corners[b1][ts], p1.corner_j[b1][ts]
        star = first_max(np.einsum("tcj,tj->tc", cb, nrm))
        cb_star = cb[np.arange(nt), star]
        nb = np.einsum("tj,tjc->tc", nrm, jb[np.arange(nt), star])
        ca, ja = p0.corners[b0][ts], p0.corner_j[b0][ts]
        q0, q1 = p0.qa[ts], p1.qa[ts]
        for c in range(4):
            r = out.take()
            na = np.einsum("tj,tjc->tc", nrm, ja[:, c])
            out.G[:, r, s0] = np.where(active[:, None], na, 0.0)
            out.G[:, r, s1] = np.where(active[:, None], -nb, 0.0)
            # Twice the margin of a single block's row: a pair row linearises both arms, so
            # its linearisation error is about the sum of two.
            value = (
                2 * st.tolerance
                - np.einsum("tj,tj->t", nrm, ca[:, c] - cb_star)
                + np.einsum("tc,tc->t", na, q0)
                - np.einsum("tc,tc->t", nb, q1)
            )
            out.h[:, r] = np.where(active, value, _VOID)


def _cross_rows(out: _Rows, st: TrajectorySettings, it: Iterate, cross: dict) -> None:
    """A palm or wrist stays out of the block the other moving hand holds: the probe and the
    block's point nearest it, each linearised in its own arm's joints."""
    ts = out.ts
    for (a, i, b, j), touch in cross.items():
        r = out.take()
        gap, nrm, nearest = (v[ts] for v in it.cross_clearance((a, i, b, j)))
        active = (gap < _ACTIVATION) & ~_exempt_near_touch(touch, ts, st)
        pa, pb = it.arms[a], it.arms[b]
        grip = pb.p[ts]
        offset = np.stack([nearest[:, 0], grip[:, 1], nearest[:, 1]], axis=1) - grip
        jb = pb.point_jacobians(offset[:, None], ts)[:, 0][:, [0, 2]]
        na = np.einsum("tj,tjc->tc", nrm, pa.probe_j[ts, i][:, [0, 2]])
        nb = np.einsum("tj,tjc->tc", nrm, jb)
        out.G[:, r, 6 * a : 6 * a + 6] = np.where(active[:, None], na, 0.0)
        out.G[:, r, 6 * b : 6 * b + 6] = np.where(active[:, None], -nb, 0.0)
        value = (
            st.clearance
            - gap
            + np.einsum("tc,tc->t", na, pa.qa[ts])
            - np.einsum("tc,tc->t", nb, pb.qa[ts])
        )
        out.h[:, r] = np.where(active, value, _VOID)


def _separation_row(out: _Rows, st: TrajectorySettings, it: Iterate) -> None:
    """Palm separation: between the two moving palms, or from the idle one."""
    ts = out.ts
    r = out.take()
    palm = [
        (6 * a, path.probes[ts, 0], path.probe_j[ts, 0], path.qa[ts])
        for a, path in enumerate(it.arms)
    ]
    others = [(None, np.broadcast_to(p, (len(ts), 3)), None, None) for p in it.idle_palms]
    (o0, c0, j0, q0), (o1, c1, j1, q1) = (palm + others)[:2]
    d = c0 - c1
    dist = np.linalg.norm(d, axis=1)
    nrm = d / np.maximum(dist, _LEAST_DISTANCE)[:, None]
    active = dist < st.separation + _ACTIVATION
    n0 = np.einsum("ti,tic->tc", nrm, j0)
    out.G[:, r, o0 : o0 + 6] = np.where(active[:, None], n0, 0.0)
    value = st.separation - dist + np.einsum("tc,tc->t", n0, q0)
    if o1 is not None:
        n1 = np.einsum("ti,tic->tc", nrm, j1)
        out.G[:, r, o1 : o1 + 6] = np.where(active[:, None], -n1, 0.0)
        value = value - np.einsum("tc,tc->t", n1, q1)
    out.h[:, r] = np.where(active, value, _VOID)


def _exempt_near_touch(
    touch: tuple[bool, bool], ts: np.ndarray, st: TrajectorySettings
) -> np.ndarray:
    """Steps ``ts`` exempt from a row between two bodies that touch at the start (the first
    ``k`` steps, while they part) or at the end (the last ``k``, while they meet)."""
    k = st.waypoint_steps
    return (touch[0] & (ts <= k)) | (touch[1] & (ts >= st.steps - k))


def held_depths(spec, it: Iterate, collisions: CollisionSet):
    """How far the two moving hands' loads reach into each other at steps 1..T-1 (-inf where
    exempt): per pair of held blocks and per palm or wrist against the other hand's blocks,
    (depths (T-1,), what collides)."""
    ts = np.arange(1, spec.settings.steps)
    flat = [block.name for am in spec.arms for block, _ in am.held]
    found = []
    for key, touch in [*collisions.pairs.items(), *collisions.cross.items()]:
        exempt = _exempt_near_touch(touch, ts, spec.settings)
        if len(key) == 2:
            gap = it.pair_clearance(key)[0][ts]
            what = f"held blocks {flat[key[0]]} and {flat[key[1]]} collide"
        else:
            a, i, b, j = key
            gap = it.cross_clearance(key)[0][ts]
            part = "palm" if i == 0 else "wrist"
            what = f"{spec.arms[a].arm} {part} hits held block {spec.arms[b].held[j][0].name}"
        found.append((np.where(exempt, -np.inf, -gap), what))
    return found


def violations(spec, it: Iterate, collisions: CollisionSet) -> tuple[float, str]:
    """Largest true constraint violation (m) along the iterate's steps 1..T-1 and what it is."""
    st = spec.settings
    T = st.steps
    ts = np.arange(1, T)
    found: list[tuple[float, str]] = [(0.0, "")]
    names = [ob.name for ob in collisions.obstacles]
    for a, (am, path) in enumerate(zip(spec.arms, it.arms, strict=True)):
        for i, (_, radius) in enumerate(probe_offsets()):
            label = f"{am.arm} {'palm' if i == 0 else 'wrist'}"
            found.append((float(np.max(radius - path.probes[ts, i, 2])), f"{label} hits the table"))
            if len(it.rects):
                gaps = it.probe_gaps[a][ts, i]
                t, j = np.unravel_index(np.argmin(gaps), gaps.shape)
                found.append((-float(gaps[t, j]), f"{label} hits {names[j]}"))
        tips = float(np.max(-path.p[ts, 2]))
        found.append((tips, f"{am.arm} fingertips hit the table"))
        for b, (block, _) in enumerate(am.held):
            skip = collisions.skips[a][b][ts]
            table = path.corners[b][ts, :, 1].min(axis=1)
            gaps = np.concatenate([it.held_gaps[a][b][ts], table[:, None]], axis=1)
            gaps = np.where(skip, np.inf, gaps)
            t, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            found.append(
                (-float(gaps[t, j]), f"held block {block.name} hits {[*names, 'table'][j]}")
            )
        if am.held:
            tilt = np.linalg.norm(np.cross(path.rot[ts, :, 1], [0.0, 1.0, 0.0]), axis=1).max()
            if tilt > st.out_of_plane:
                found.append((float(tilt), f"{am.arm} turns out of the image plane"))
    for depth, what in held_depths(spec, it, collisions):
        found.append((float(depth.max()), what))
    palms = [path.probes[ts, 0] for path in it.arms] + list(it.idle_palms)
    dist = float(np.min(np.linalg.norm(palms[0] - palms[1], axis=-1)))
    if st.separation - dist > st.tolerance:
        found.append((st.separation - dist, "the hands come too close"))
    return max(found, key=lambda f: f[0])
