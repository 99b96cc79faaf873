"""Agreement of predictions with data: (weighted) Pearson r and RMSE, vectorised over samples."""

from __future__ import annotations

import numpy as np


def pearson_r(x: np.ndarray, y: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """(Weighted) Pearson r along the last axis; NaN where either side is constant."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    w = np.ones(np.broadcast_shapes(x.shape, y.shape)) if w is None else np.asarray(w, float)
    total = w.sum(-1, keepdims=True)
    dx = x - (w * x).sum(-1, keepdims=True) / total
    dy = y - (w * y).sum(-1, keepdims=True) / total
    sxy = (w * dx * dy).sum(-1)
    sxx, syy = (w * dx * dx).sum(-1), (w * dy * dy).sum(-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = sxy / np.sqrt(sxx * syy)
    tiny = 1e-12 * np.maximum(1.0, total[..., 0])
    return np.where((sxx > tiny) & (syy > tiny), r, np.nan)


def rmse(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(x) - np.asarray(y)) ** 2)))
