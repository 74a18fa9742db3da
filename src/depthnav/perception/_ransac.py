"""Private NumPy kernels of the floor calibration: plane hypotheses, vectorised scoring,
RANSAC with an adaptive iteration count, and the noise-weighted least-squares refit.

Planes are ``n . p + d = 0`` with ``n`` a unit vector, in whatever frame the points are
given (the calibration uses the optical frame).  No logging, no config objects: arrays and
numbers in, arrays and numbers out.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = [
    "plane_from_moments",
    "plane_hypotheses",
    "ransac_iterations",
    "ransac_plane",
    "score_hypotheses",
    "weighted_moments",
    "weighted_plane_fit",
]


def plane_hypotheses(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planes through point triplets, shapes (K, 3) each -> normals (K, 3), d (K,), valid (K,).

    Normals are unit vectors oriented so that ``d >= 0`` (the origin, i.e. the camera,
    lies on the side the normal points to).  ``valid`` is False for (near-)collinear
    triplets.
    """
    a = p1 - p0
    b = p2 - p0
    n = np.empty_like(a)
    n[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    n[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    n[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    norm = np.sqrt(np.einsum("ij,ij->i", n, n))
    scale = np.sqrt(np.einsum("ij,ij->i", a, a) * np.einsum("ij,ij->i", b, b))
    valid = norm > 1e-6 * np.maximum(scale, 1e-12)
    n = n / np.where(valid, norm, 1.0)[:, None]
    d = -np.einsum("ij,ij->i", n, p0)
    flip = d < 0
    n[flip] *= -1.0
    d[flip] *= -1.0
    return n, d, valid


def score_hypotheses(points: np.ndarray, thresh: np.ndarray, normals: np.ndarray,
                     d: np.ndarray) -> np.ndarray:
    """Inlier count of every hypothesis: ``|n_k . p_i + d_k| <= thresh_i``, shape (K,)."""
    res = points @ normals.T
    res += d[None, :]
    np.abs(res, out=res)
    return np.count_nonzero(res <= thresh[:, None], axis=0)


def ransac_iterations(inlier_ratio: float, confidence: float, sample_size: int = 3) -> float:
    """Iterations needed to draw one all-inlier sample with probability ``confidence``."""
    w = min(max(inlier_ratio, 0.0), 1.0) ** sample_size
    if w >= 1.0:
        return 1.0
    if w <= 0.0:
        return math.inf
    return math.log(1.0 - confidence) / math.log(1.0 - w)


def ransac_plane(
    points: np.ndarray,
    thresh: np.ndarray,
    rng: np.random.Generator,
    accept: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    *,
    confidence: float = 0.999,
    max_iter: int = 500,
    min_iter: int = 16,
    early_exit_ratio: float = 0.95,
    batch: int = 32,
) -> tuple[np.ndarray, float, int, int]:
    """Best plane of ``points`` (M, 3) by inlier count.

    ``accept(normals, d) -> bool mask`` drops hypotheses (e.g. inconsistent with a prior)
    before scoring.  Hypotheses are drawn and scored ``batch`` at a time; the loop stops
    after the iteration count that ``confidence`` requires for the best inlier ratio so far,
    at ``max_iter``, or as soon as the best ratio reaches ``early_exit_ratio``.

    Returns ``(normal, d, inlier_count, iterations)``; ``inlier_count`` is 0 when no
    acceptable hypothesis was found.
    """
    m = points.shape[0]
    best_n = np.array([0.0, 0.0, 0.0])
    best_d = 0.0
    best_count = 0
    it = 0
    if m < 3:
        return best_n, best_d, 0, 0
    need = float(max_iter)
    while it < max_iter and (it < min_iter or it < need):
        k = min(batch, max_iter - it)
        idx = rng.integers(0, m, size=(k, 3))
        n, d, valid = plane_hypotheses(points[idx[:, 0]], points[idx[:, 1]], points[idx[:, 2]])
        valid &= (idx[:, 0] != idx[:, 1]) & (idx[:, 0] != idx[:, 2]) & (idx[:, 1] != idx[:, 2])
        if accept is not None:
            valid &= accept(n, d)
        it += k
        if not valid.any():
            continue
        n, d = n[valid], d[valid]
        counts = score_hypotheses(points, thresh, n, d)
        j = int(np.argmax(counts))
        if counts[j] > best_count:
            best_count = int(counts[j])
            best_n, best_d = n[j].copy(), float(d[j])
            need = ransac_iterations(best_count / m, confidence)
            if best_count >= early_exit_ratio * m:
                break
    return best_n, best_d, best_count, it


def weighted_plane_fit(points: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, float]:
    """Plane minimising ``sum w_i (n . p_i + d)^2`` with ``|n| = 1`` (weighted total LSQ).

    The weighted centroid lies on the plane; ``n`` is the eigenvector of the weighted
    scatter matrix with the smallest eigenvalue, oriented so that ``d >= 0``.
    """
    return plane_from_moments(*weighted_moments(points, weights))


def weighted_moments(points: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The weighted centroid (3,) and scatter matrix (3, 3) of ``points`` (N, 3), the
    weights normalised to sum 1."""
    w = weights / weights.sum()
    c = w @ points
    q = points - c
    return c, (q * w[:, None]).T @ q


def plane_from_moments(centroid: np.ndarray, scatter: np.ndarray) -> tuple[np.ndarray, float]:
    """The plane through ``centroid`` whose normal is the smallest-eigenvalue eigenvector of
    the (weighted) ``scatter`` matrix, oriented so that ``d >= 0``."""
    _, vecs = np.linalg.eigh(scatter)
    n = vecs[:, 0]
    d = -float(n @ centroid)
    if d < 0:
        n, d = -n, -d
    return n, d
