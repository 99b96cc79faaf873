"""Planar clearance between the hand's probe spheres, held blocks and the blocks on the table.

Everything is in the image plane. A hand is probed by two spheres (palm and wrist); a held block
by its rectangle. Each query returns a separating half-space ``n . p >= support`` (normal ``n``
pointing away from the obstacle), which the trajectory program linearises: keeping a point, or
all four corners of a held block, on the far side of that line keeps them out of the obstacle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Obstacle:
    """A rectangle (counter-clockwise corners, shape (4, 2)) or the table (``corners=None``)."""

    name: str
    corners: np.ndarray | None

    def support(self, normal: np.ndarray) -> float:
        """max over the obstacle of normal . x (the table is the half-plane z <= 0)."""
        if self.corners is None:
            return 0.0 if normal[1] >= 0 else np.inf
        return float(np.max(self.corners @ normal))


TABLE_OBSTACLE = Obstacle("table", None)

#: Candidates within this (m) of the best are a tie, won by the first: a canonical rule, so that
#: values equal in exact arithmetic (a face's two corners along its normal, a block as far
#: beyond another's side as above its top) do not pick a different row by last-bit noise; and a
#: distance within it of a threshold meets the threshold (a table place on the 5 mm grid exactly
#: the place gap from a block: its verdict was the sign of a 1e-16 rounding error). A
#: micrometre: far below any distance the model means, far above last-bit noise and the 1e-9 m
#: perturbation the reproducibility benchmark applies.
TIE = 1e-6


def first_max(values: np.ndarray) -> np.ndarray:
    """Index (along the last axis) of the first value within :data:`TIE` of the largest."""
    return np.argmax(values >= values.max(axis=-1, keepdims=True) - TIE, axis=-1)


def nearest_first(gaps: np.ndarray) -> np.ndarray:
    """Indices sorting ``gaps`` (along the last axis) ascending, gaps that round to the same
    multiple of :data:`TIE` in index order (see :func:`first_max`). Rounding, not flooring:
    the scenes' round distances (3 cm) sit at a grid point, not at a rounding boundary."""
    return np.argsort(np.round(gaps / TIE), axis=-1, kind="stable")


def point_clearance(p: np.ndarray, radius: float, obstacle: Obstacle) -> tuple[float, np.ndarray]:
    """Signed clearance of a sphere from an obstacle (< 0: overlap) and the separating normal."""
    if obstacle.corners is None:
        return float(p[1] - radius), np.array([0.0, 1.0])
    gap, normal = point_clearances(p, np.asarray(radius), obstacle.corners)
    return float(gap), normal


def point_clearances(
    points: np.ndarray, radii: np.ndarray, rectangles: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`point_clearance` of spheres (centres (..., 2), radii (...)) against rectangles
    (corners (..., 4, 2)), batch shapes broadcast against each other (e.g. (N, 1) against (1, M)
    for all pairs, or (N,) against (N,) for one rectangle per sphere): gaps (...) and normals
    (..., 2)."""
    centre = rectangles.mean(axis=-2)
    u = rectangles[..., 1, :] - rectangles[..., 0, :]
    v = rectangles[..., 3, :] - rectangles[..., 0, :]
    half = np.stack([np.linalg.norm(u, axis=-1), np.linalg.norm(v, axis=-1)], axis=-1) / 2
    axes = np.stack([u / (2 * half[..., :1]), v / (2 * half[..., 1:])], axis=-2)  # (..., 2, 2)
    d = points - centre
    local = np.einsum("...j,...kj->...k", d, axes)
    q = np.abs(local) - half
    sign = np.where(local >= 0, 1.0, -1.0)
    out = np.maximum(q, 0.0)
    outside = np.linalg.norm(out, axis=-1)
    is_out = outside > 0
    ln = sign * out / np.where(is_out, outside, 1.0)[..., None]
    k = first_max(q)
    inside_dir = np.where(np.arange(2) == k[..., None], sign, 0.0)
    ln = np.where(is_out[..., None], ln, inside_dir)
    dist = np.where(is_out, outside, q.max(axis=-1))
    normals = np.einsum("...k,...kj->...j", ln, axes)
    return dist - radii, normals


def polygon_clearance(corners: np.ndarray, obstacle: Obstacle) -> tuple[float, np.ndarray]:
    """Signed clearance of a held block's rectangle from an obstacle, and the separating normal.

    The separating-axis distance over the rectangles' edge normals: the exact gap when a face
    separates them, a lower bound otherwise (corner to corner), so a constraint built on it is
    conservative; negative values are the depth of the least overlap.
    """
    if obstacle.corners is None:
        return float(corners[:, 1].min()), np.array([0.0, 1.0])
    gap, normal = polygon_clearances(corners, obstacle.corners)
    return float(gap), normal


def polygon_clearances(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`polygon_clearance` of rectangles ``a`` (corners (..., 4, 2)) against obstacle
    rectangles ``b`` (corners (..., 4, 2)), batch shapes broadcast against each other (e.g.
    (N, 1) against (1, M) for all pairs): gaps (...) and normals (..., 2)."""
    a, b = np.broadcast_arrays(a, b)
    edges = np.stack(
        [
            a[..., 1, :] - a[..., 0, :],
            a[..., 3, :] - a[..., 0, :],
            b[..., 1, :] - b[..., 0, :],
            b[..., 3, :] - b[..., 0, :],
        ],
        axis=-2,
    )  # (..., 4 axes, 2)
    axes = np.stack([edges[..., 1], -edges[..., 0]], axis=-1)
    axes = axes / np.linalg.norm(axes, axis=-1, keepdims=True)
    pa = np.einsum("...ck,...ak->...ca", a, axes)  # (..., 4 corners, 4 axes)
    pb = np.einsum("...ck,...ak->...ca", b, axes)
    forward = pa.min(axis=-2) - pb.max(axis=-2)  # A beyond B along +axis
    backward = pb.min(axis=-2) - pa.max(axis=-2)  # A beyond B along -axis
    both = np.concatenate([forward, backward], axis=-1)  # (..., 8)
    k = first_max(both)
    gaps = np.take_along_axis(both, k[..., None], axis=-1)[..., 0]
    sign = np.where(k < 4, 1.0, -1.0)
    normals = np.take_along_axis(axes, (k % 4)[..., None, None], axis=-2)[..., 0, :]
    return gaps, normals * sign[..., None]
