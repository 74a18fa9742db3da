"""A 2D pose graph and its robust sparse Levenberg-Marquardt solver (scipy.sparse).

Nodes are poses ``(x_m, y_m, yaw_rad)`` in the map frame; an edge ``(i, j, z, info)`` says
"node ``j`` seen from node ``i`` is ``z``" with information matrix ``info`` (3 x 3, inverse
covariance in m / rad). The error of an edge is ``e = z^-1 ⊕ (x_i^-1 ⊕ x_j)`` written as
``[R_z^T (R_i^T (t_j - t_i) - t_z), wrap(th_j - th_i - th_z)]``; the solver minimises
``sum rho(e^T info e)`` with ``rho`` a robust kernel (Huber or Cauchy, by iteratively
re-weighted least squares) and node 0 held fixed (the gauge).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import ConfigError, InputError

__all__ = ["PoseGraph", "SolveReport", "ROBUST_KERNELS"]

ROBUST_KERNELS = ("none", "huber", "cauchy")


@dataclass(frozen=True)
class SolveReport:
    """Outcome of one :meth:`PoseGraph.optimize` call (cost = sum of robust chi^2)."""

    iterations: int
    initial_cost: float
    final_cost: float


def _robust_weight(chi2: NDArray[np.float64], kernel: str, delta: float) -> NDArray[np.float64]:
    if kernel == "huber":
        r = np.sqrt(chi2)
        return np.where(r <= delta, 1.0, delta / np.maximum(r, 1e-300))
    if kernel == "cauchy":
        return 1.0 / (1.0 + chi2 / (delta * delta))
    return np.ones_like(chi2)


def _robust_cost(chi2: NDArray[np.float64], kernel: str, delta: float) -> float:
    if kernel == "huber":
        r = np.sqrt(chi2)
        return float(np.where(r <= delta, chi2, 2.0 * delta * r - delta * delta).sum())
    if kernel == "cauchy":
        return float((delta * delta * np.log1p(chi2 / (delta * delta))).sum())
    return float(chi2.sum())


@dataclass
class PoseGraph:
    """Poses and relative-pose constraints; :meth:`optimize` moves the poses in place."""

    poses: list[NDArray[np.float64]] = field(default_factory=list)
    edges_i: list[int] = field(default_factory=list)
    edges_j: list[int] = field(default_factory=list)
    edges_z: list[NDArray[np.float64]] = field(default_factory=list)
    edges_info: list[NDArray[np.float64]] = field(default_factory=list)
    edges_robust: list[bool] = field(default_factory=list)

    def add_node(self, pose: ArrayLike) -> int:
        p = np.asarray(pose, np.float64).reshape(3)
        if not np.all(np.isfinite(p)):
            raise InputError(f"pose graph node must be finite, got {p}")
        self.poses.append(p.copy())
        return len(self.poses) - 1

    def add_edge(self, i: int, j: int, z: ArrayLike, info: ArrayLike,
                 robust: bool = True) -> None:
        """Constraint "``j`` seen from ``i`` is ``z``"; ``robust`` applies the kernel to it."""
        n = len(self.poses)
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise InputError(f"edge ({i}, {j}) needs two distinct nodes of 0..{n - 1}")
        om = np.asarray(info, np.float64).reshape(3, 3)
        if not np.allclose(om, om.T) or np.any(np.linalg.eigvalsh(om) <= 0):
            raise InputError("edge information must be symmetric positive definite")
        self.edges_i.append(int(i))
        self.edges_j.append(int(j))
        self.edges_z.append(np.asarray(z, np.float64).reshape(3).copy())
        self.edges_info.append(om)
        self.edges_robust.append(bool(robust))

    def __len__(self) -> int:
        return len(self.poses)

    def chi2(self) -> NDArray[np.float64]:
        """``e^T info e`` of every edge at the current poses."""
        e = self.errors()
        return np.einsum("ea,eab,eb->e", e, np.asarray(self.edges_info).reshape(-1, 3, 3), e)

    def remove_edges(self, drop: NDArray[np.bool_]) -> int:
        """Remove the edges where ``drop`` (E,) is true; returns how many."""
        keep = ~np.asarray(drop, bool)
        for name in ("edges_i", "edges_j", "edges_z", "edges_info", "edges_robust"):
            old = getattr(self, name)
            setattr(self, name, [v for v, k in zip(old, keep, strict=True) if k])
        return int((~keep).sum())

    @property
    def n_edges(self) -> int:
        return len(self.edges_i)

    def pose_array(self) -> NDArray[np.float64]:
        return np.array(self.poses, np.float64).reshape(-1, 3)

    def errors(self, x: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Edge errors ``(E, 3)`` at poses ``x`` (default: the current ones)."""
        x = self.pose_array() if x is None else x
        e, _, _ = self._linearize(x, jacobians=False)
        return e

    def _linearize(self, x: NDArray[np.float64], jacobians: bool = True):
        i = np.asarray(self.edges_i, np.int64)
        j = np.asarray(self.edges_j, np.int64)
        z = np.asarray(self.edges_z, np.float64).reshape(-1, 3)
        xi, xj = x[i], x[j]
        ci, si = np.cos(xi[:, 2]), np.sin(xi[:, 2])
        cz, sz = np.cos(z[:, 2]), np.sin(z[:, 2])
        dx, dy = xj[:, 0] - xi[:, 0], xj[:, 1] - xi[:, 1]
        tx = ci * dx + si * dy - z[:, 0]
        ty = -si * dx + ci * dy - z[:, 1]
        e = np.column_stack([cz * tx + sz * ty, -sz * tx + cz * ty,
                             (xj[:, 2] - xi[:, 2] - z[:, 2] + np.pi) % (2 * np.pi) - np.pi])
        if not jacobians:
            return e, None, None
        # d(R_i^T dt)/d(th_i) = [[-s, c], [-c, -s]] dt
        dtx = -si * dx + ci * dy
        dty = -ci * dx - si * dy
        ja = np.zeros((len(i), 3, 3))
        jb = np.zeros((len(i), 3, 3))
        # rows: R_z^T applied to the 2 translation rows
        # d/d t_i of (R_i^T dt) = -R_i^T ; d/d t_j = R_i^T
        rit = np.stack([np.stack([ci, si], -1), np.stack([-si, ci], -1)], -2)  # (E, 2, 2)
        rzt = np.stack([np.stack([cz, sz], -1), np.stack([-sz, cz], -1)], -2)
        m = rzt @ rit
        ja[:, :2, :2] = -m
        ja[:, :2, 2] = (rzt @ np.stack([dtx, dty], -1)[..., None])[..., 0]
        ja[:, 2, 2] = -1.0
        jb[:, :2, :2] = m
        jb[:, 2, 2] = 1.0
        return e, ja, jb

    def optimize(self, iterations: int = 20, kernel: str = "cauchy", delta: float = 1.0,
                 tolerance: float = 1e-6) -> SolveReport:
        """Robust Levenberg-Marquardt; node 0 fixed. Poses are updated in place."""
        import scipy.sparse as sp
        from scipy.sparse.linalg import spsolve

        if kernel not in ROBUST_KERNELS:
            raise ConfigError(f"robust kernel must be one of {', '.join(ROBUST_KERNELS)}, "
                              f"got {kernel!r}")
        if not (delta > 0 and math.isfinite(delta)):
            raise ConfigError(f"robust kernel delta must be > 0, got {delta!r}")
        n = len(self.poses)
        if n < 2 or not self.edges_i:
            return SolveReport(0, 0.0, 0.0)
        x = self.pose_array()
        info = np.asarray(self.edges_info, np.float64)
        robust = np.asarray(self.edges_robust, bool)
        i_idx = np.asarray(self.edges_i, np.int64)
        j_idx = np.asarray(self.edges_j, np.int64)

        def cost_of(e: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
            chi2 = np.einsum("ea,eab,eb->e", e, info, e)
            c_rob = _robust_cost(chi2[robust], kernel, delta)
            return c_rob + float(chi2[~robust].sum()), chi2

        e, ja, jb = self._linearize(x)
        cost, chi2 = cost_of(e)
        initial = cost
        lam = 1e-4
        it = 0
        # sparsity pattern of the 3x3 blocks of H (i,i), (i,j), (j,i), (j,j) per edge
        bi = np.concatenate([i_idx, i_idx, j_idx, j_idx])
        bj = np.concatenate([i_idx, j_idx, i_idx, j_idx])
        rows = (3 * bi[:, None, None] + np.arange(3)[None, :, None]).repeat(3, 2)
        cols = (3 * bj[:, None, None] + np.arange(3)[None, None, :]).repeat(3, 1)
        rows, cols = rows.ravel(), cols.ravel()
        for _ in range(iterations):
            it += 1
            w = np.ones(len(chi2))
            w[robust] = _robust_weight(chi2[robust], kernel, delta)
            om = info * w[:, None, None]
            ja_t = np.transpose(ja, (0, 2, 1))
            jb_t = np.transpose(jb, (0, 2, 1))
            h_ii = ja_t @ om @ ja
            h_ij = ja_t @ om @ jb
            h_jj = jb_t @ om @ jb
            blocks = np.concatenate([h_ii, h_ij, np.transpose(h_ij, (0, 2, 1)), h_jj])
            hmat = sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(3 * n, 3 * n)).tocsc()
            g_i = (ja_t @ (om @ e[..., None]))[..., 0]
            g_j = (jb_t @ (om @ e[..., None]))[..., 0]
            b = np.zeros(3 * n)
            np.add.at(b, (3 * i_idx[:, None] + np.arange(3)).ravel(), g_i.ravel())
            np.add.at(b, (3 * j_idx[:, None] + np.arange(3)).ravel(), g_j.ravel())
            hmat = hmat[3:, 3:]
            b = b[3:]
            diag = hmat.diagonal()
            improved = False
            for _ in range(10):
                a = hmat + sp.diags(lam * (diag + 1e-9))
                dx = -spsolve(a.tocsc(), b)
                if not np.all(np.isfinite(dx)):
                    lam *= 10.0
                    continue
                xn = x.copy()
                xn[1:] += dx.reshape(-1, 3)
                xn[:, 2] = (xn[:, 2] + np.pi) % (2 * np.pi) - np.pi
                en, jan, jbn = self._linearize(xn)
                cn, chi2n = cost_of(en)
                if cn < cost:
                    rel = (cost - cn) / max(cost, 1e-300)
                    x, e, ja, jb, cost, chi2 = xn, en, jan, jbn, cn, chi2n
                    lam = max(lam / 10.0, 1e-9)
                    improved = True
                    break
                lam *= 10.0
            if not improved or rel < tolerance:
                break
        for k in range(n):
            self.poses[k] = x[k]
        return SolveReport(it, initial, cost)
