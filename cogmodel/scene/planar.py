"""Contact geometry of convex polygons in the image plane (blocks are rectangles there).

Small and exact on purpose: the relations the planner starts from are read off these numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Contact:
    """How polygon A meets polygon B.

    ``gap``: the distance between them when apart (>= 0), minus the penetration depth when they
    overlap (< 0). ``normal``: unit vector at the closest features, pointing from B towards A.
    """

    gap: float
    normal: tuple[float, float]


def _edge_normals(poly: np.ndarray) -> np.ndarray:
    """Outward unit normals of a counter-clockwise polygon's edges, shape (n, 2)."""
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    return normals / np.linalg.norm(normals, axis=1, keepdims=True)


def _points_to_edges(points: np.ndarray, poly: np.ndarray) -> float:
    """Least distance from any of ``points`` (k, 2) to any edge of the polygon ``poly`` (n, 2)."""
    a = poly[None, :, :]
    ab = np.roll(poly, -1, axis=0)[None] - a
    ap = points[:, None, :] - a
    t = np.clip(
        (ap[..., 0] * ab[..., 0] + ap[..., 1] * ab[..., 1])
        / (ab[..., 0] * ab[..., 0] + ab[..., 1] * ab[..., 1]),
        0.0,
        1.0,
    )
    d = ap - t[..., None] * ab
    return float(np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]).min())


def _penetration(a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
    """Separating-axis test: (depth, axis from B to A); depth <= 0 means separated."""
    best_depth, best_axis = np.inf, np.zeros(2)
    for axis in np.vstack([_edge_normals(a), _edge_normals(b)]):
        pa, pb = a @ axis, b @ axis
        depth = min(pa.max() - pb.min(), pb.max() - pa.min())
        if depth < best_depth:
            # Orient the axis from B towards A.
            sign = 1.0 if (pa.mean() - pb.mean()) >= 0 else -1.0
            best_depth, best_axis = depth, sign * axis
    return float(best_depth), best_axis


def contact(a: np.ndarray, b: np.ndarray) -> Contact:
    """The contact between two counter-clockwise convex polygons given as (n, 2) corner arrays.

    The normal is the separating axis of least overlap: for touching or slightly overlapping
    boxes that is the face normal at the contact (up for a block standing on another, the
    support's side face for a block leaning on it), which is what the support relations need.
    """
    depth, axis = _penetration(a, b)
    normal = (float(axis[0]), float(axis[1]))
    if depth > 0:
        return Contact(-depth, normal)
    return Contact(min(_points_to_edges(a, b), _points_to_edges(b, a)), normal)
