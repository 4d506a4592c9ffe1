"""Local Maximum Entropy basis: values and gradients at arbitrary points.

See :mod:`lmesim.basis.kernels` for the equations (3.16)-(3.21). This module adds
the neighbour search (:mod:`lmesim.basis.neighbours`), warm starts and the error
reporting. Below :data:`lmesim.core.jit.SMALL_PAIRS` point-node pairs the numpy twin of
the kernel runs (:mod:`lmesim.basis.numpy_kernels`, no numba start-up).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from lmesim.basis import numpy_kernels
from lmesim.basis.kernels import (
    STATUS_NOT_CONVERGED,
    STATUS_SINGULAR,
    STATUS_TOO_FEW,
    lme_evaluate,
)
from lmesim.basis.neighbours import find_neighbours, find_neighbours_kdtree, support_radius
from lmesim.core.errors import InputError
from lmesim.core.jit import use_numba

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

#: Default truncation tolerance of the support radius (formulation notes §1): neighbours within
#: ``h sqrt(-ln TOL / gamma)`` (2.77 h at gamma 1.8). Chosen by measurement (docs/validation.md,
#: "Support truncation TOL"): against 1e-10 it moves the sticking upsetting's end force by up to
#: 7e-6 relative and the Taylor bar's final length by 4e-5, with 0.6 x the neighbours (below gamma
#: 4.3), and a coupled Newton step at 1e4 unknowns costs 15-26 % less (docs/performance.md).
DEFAULT_SUPPORT_TOL = 1e-6
#: the nearest the default truncation comes to a point, in units of h. With the symmetric gradient
#: correction the irregular patch test misses round-off where a tight radius meets a moderate
#: gamma: at 1.3 h the F error is 3.5e-5, 2.6e-7, 1.4e-9, 5.7e-11 and 7e-14 at gamma 4, 6, 8.02,
#: 9.44 and 12; at 1.7 h one of 48 irregular sets still fails at gamma 5 (1.1e-9), none from
#: 1.75 h (review of 67611ee). Above gamma 4.3 the default TOL is therefore smaller than 1e-6
#: (wider supports than 1e-10 gave from gamma 7.1 on).
MIN_DEFAULT_SUPPORT_RADIUS = 1.8
#: the gamma from which :data:`MIN_DEFAULT_SUPPORT_RADIUS` sets the default TOL (4.26)
FLOOR_FROM_GAMMA = -math.log(DEFAULT_SUPPORT_TOL) / MIN_DEFAULT_SUPPORT_RADIUS**2


def default_support_tol(gamma: float) -> float:
    """The truncation TOL used when none is given: :data:`DEFAULT_SUPPORT_TOL`, or less where
    ``gamma`` is so large (from :data:`FLOOR_FROM_GAMMA`) that it would truncate closer than
    :data:`MIN_DEFAULT_SUPPORT_RADIUS` h: ``TOL = exp(-gamma 1.8^2)`` (5.2e-12 at gamma 8.02),
    never below the smallest normal float (gamma above about 218 then truncates closer than 1.8 h;
    LME is the linear interpolant there anyway)."""
    tol = math.exp(-float(gamma) * MIN_DEFAULT_SUPPORT_RADIUS**2)
    return max(min(DEFAULT_SUPPORT_TOL, tol), sys.float_info.min)


#: Default dimensionless Newton tolerance on |r| (relative to h).
DEFAULT_NEWTON_TOL = 1e-14


def lme_kernel(pairs: int):
    """The LME kernel for ``pairs`` point-node pairs: numba's, or below ``SMALL_PAIRS`` its numpy twin.

    Both take ``(points, h, gamma, nodes, offsets, indices, lam, tol, max_iter)`` and
    return ``(values, grads, status, iterations)`` (:func:`lmesim.basis.kernels.lme_evaluate`).
    """
    return lme_evaluate if use_numba(pairs) else numpy_kernels.lme_evaluate


class BasisError(InputError):
    """The LME basis cannot be evaluated at a point; the message names it."""


@dataclass
class ShapeFunctions:
    """LME values and gradients at ``m`` points, stored CSR by point.

    Attributes
    ----------
    offsets : (m + 1,) int64
    indices : (nnz,) int64 node index of each entry
    values : (nnz,) p_a(x_q)
    grads : (nnz, d) grad p_a(x_q), 1/m
    n_nodes : number of nodes (columns)
    lam : (m, d) converged scaled multipliers (warm start for the next call)
    iterations : (m,) Newton iterations used
    """

    offsets: np.ndarray
    indices: np.ndarray
    values: np.ndarray
    grads: np.ndarray
    n_nodes: int
    lam: np.ndarray
    iterations: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n_points(self) -> int:
        return self.offsets.shape[0] - 1

    @property
    def dim(self) -> int:
        return self.grads.shape[1]

    def neighbour_counts(self) -> np.ndarray:
        """(m,) number of nodes in each point's neighbourhood."""
        return np.diff(self.offsets)

    def row_of_entry(self) -> np.ndarray:
        """(nnz,) the point each CSR entry belongs to."""
        return np.repeat(np.arange(self.n_points), self.neighbour_counts())

    def _csr(self, data: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((data, self.indices, self.offsets), shape=(self.n_points, self.n_nodes))

    def matrix(self) -> sp.csr_matrix:
        """(m, n) sparse matrix of values: ``u(x_q) = (N @ u)[q]``."""
        if "N" not in self._cache:
            self._cache["N"] = self._csr(self.values)
        return self._cache["N"]

    def grad_matrix(self, k: int) -> sp.csr_matrix:
        """(m, n) sparse matrix of d p_a / d x_k."""
        key = f"G{k}"
        if key not in self._cache:
            self._cache[key] = self._csr(np.ascontiguousarray(self.grads[:, k]))
        return self._cache[key]

    def interpolate(self, nodal: np.ndarray) -> np.ndarray:
        """Values at the points of a nodal field (n,) or (n, c) -> (m,) or (m, c)."""
        return self.matrix() @ nodal

    def gradient(self, nodal: np.ndarray) -> np.ndarray:
        """Gradient at the points: (n,) -> (m, d); (n, c) -> (m, c, d)."""
        g = [self.grad_matrix(k) @ nodal for k in range(self.dim)]
        return np.stack(g, axis=-1)


class LMEBasis:
    """LME shape functions over a node set (eqs 3.19-3.20).

    Parameters
    ----------
    nodes : (n, d) node positions, metres
    gamma : locality parameter gamma = beta h^2 (dimensionless, > 0)
    support_tol : shape function truncation value TOL: neighbours are the nodes
        within ``h sqrt(-ln TOL / gamma)`` (None: :func:`default_support_tol`)
    newton_tol : tolerance on the dimensionless residual |r| of the multiplier
        problem (scaled with h, as the gradients' consistency requires)
    max_iter : Newton iterations before a point is reported as not converged
    """

    def __init__(
        self,
        nodes: np.ndarray,
        gamma: float = 1.8,
        support_tol: float | None = None,
        newton_tol: float = DEFAULT_NEWTON_TOL,
        max_iter: int = 100,
    ):
        self.nodes = np.ascontiguousarray(nodes, dtype=float)
        if self.nodes.ndim != 2:
            raise BasisError(f"nodes must be (n, d), got shape {self.nodes.shape}")
        if not gamma > 0:
            raise BasisError(f"gamma must be > 0, got {gamma}")
        if support_tol is None and gamma > 0:
            support_tol = default_support_tol(gamma)
        if not 0 < support_tol < 1:
            raise BasisError(f"support_tol must be in (0, 1), got {support_tol}")
        if not newton_tol > 0:
            raise BasisError(f"newton_tol must be > 0, got {newton_tol}")
        self.gamma = float(gamma)
        self.support_tol = float(support_tol)
        self.newton_tol = float(newton_tol)
        self.max_iter = int(max_iter)
        self._tree: cKDTree | None = None

    @property
    def tree(self) -> cKDTree:
        """scipy KD-tree over the nodes, built on first use (the search itself uses a cell list)."""
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self.nodes)
        return self._tree

    @property
    def dim(self) -> int:
        return self.nodes.shape[1]

    def neighbourhoods(self, points: np.ndarray, h: np.ndarray,
                       required: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """CSR neighbour lists ``(offsets, indices)`` of ``points`` (m, d) with lengths ``h`` (m,).

        The nodes within the support radius of each point (cell-list search), plus the
        ``required`` (m, r) nodes (-1 = none) that the radius missed.
        """
        radius = support_radius(h, self.gamma, self.support_tol)
        if self.dim > 3:  # the cell list pads coordinates to three
            return find_neighbours_kdtree(self.tree, points, radius, required)
        return find_neighbours(self.nodes, points, radius, required)

    def evaluate(
        self,
        points: np.ndarray,
        h: np.ndarray | float,
        required: np.ndarray | None = None,
        lam0: np.ndarray | None = None,
        neighbours: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> ShapeFunctions:
        """Shape functions and gradients at ``points``.

        Parameters
        ----------
        points : (m, d) evaluation points, metres
        h : (m,) or scalar characteristic length, metres
        required : (m, r) node indices always kept in the neighbourhood (host
            simplex vertices), -1 for none
        lam0 : (m, d) warm start for the scaled multipliers (default zeros)
        neighbours : precomputed ``(offsets, indices)``, reused as they are

        Raises
        ------
        BasisError
            naming the first point that is outside the hull of its neighbours,
            has a degenerate neighbourhood or did not converge.
        """
        points = np.ascontiguousarray(np.atleast_2d(points), dtype=float)
        m, d = points.shape
        if d != self.dim:
            raise BasisError(f"points are {d}D but the nodes are {self.dim}D")
        h = np.ascontiguousarray(np.broadcast_to(np.asarray(h, dtype=float), (m,)))
        if np.any(~(h > 0)):
            q = int(np.argmin(h > 0))
            raise BasisError(f"point {q} at {points[q].tolist()} has h = {h[q]} (must be > 0)")
        offsets, indices = neighbours if neighbours is not None else self.neighbourhoods(
            points, h, required)
        lam = np.zeros((m, d)) if lam0 is None else np.array(lam0, dtype=float, copy=True)
        gamma = np.full(m, self.gamma)
        kernel = lme_kernel(indices.shape[0])
        values, grads, status, iters = kernel(
            points, h, gamma, self.nodes, offsets, indices, lam, self.newton_tol, self.max_iter
        )
        if np.any(status) and required is not None and np.shape(required)[1] == d + 1:
            # Retry from the multiplier that reproduces the host simplex's barycentric
            # coordinates (exact when only its vertices are neighbours): needed for
            # slivers, whose small h puts the vertices 10+ h away and underflows p_a.
            bad = np.flatnonzero(status)
            guess = _barycentric_multiplier(points[bad], h[bad], self.nodes, np.asarray(required)[bad],
                                            self.gamma)
            sub_off = np.concatenate([[0], np.cumsum(offsets[bad + 1] - offsets[bad])])
            sub_idx = np.concatenate([indices[offsets[q]:offsets[q + 1]] for q in bad])
            v2, g2, st2, it2 = kernel(points[bad], h[bad], gamma[bad], self.nodes, sub_off, sub_idx,
                                            guess, self.newton_tol, self.max_iter)
            for j, q in enumerate(bad):
                if st2[j] == 0:
                    values[offsets[q]:offsets[q + 1]] = v2[sub_off[j]:sub_off[j + 1]]
                    grads[offsets[q]:offsets[q + 1]] = g2[sub_off[j]:sub_off[j + 1]]
                    lam[q] = guess[j]
                    iters[q] = it2[j]
            status[bad] = st2
        if np.any(status):
            q = int(np.flatnonzero(status)[0])
            raise BasisError(self._explain(points, offsets, indices, status, q))
        return ShapeFunctions(offsets, indices, values, grads, self.nodes.shape[0], lam, iters)

    def _explain(self, points, offsets, indices, status, q) -> str:
        nbr = indices[offsets[q]:offsets[q + 1]]
        where = f"point {q} at {np.round(points[q], 12).tolist()} m"
        nfail = int(np.count_nonzero(status))
        tail = f" ({nfail} point(s) failed)"
        if status[q] == STATUS_TOO_FEW:
            return (f"{where} has {nbr.size} neighbour nodes, fewer than d+1 = {self.dim + 1}; "
                    f"raise support_tol's radius or add nodes{tail}")
        if not _inside_hull(self.nodes[nbr], points[q]):
            return (f"{where} lies outside the convex hull of its {nbr.size} neighbour nodes; "
                    f"LME is defined on conv X only{tail}")
        if status[q] == STATUS_SINGULAR:
            return f"{where} has a degenerate neighbourhood ({nbr.size} nodes){tail}"
        assert status[q] == STATUS_NOT_CONVERGED
        return (f"{where}: the LME multiplier did not converge in {self.max_iter} Newton "
                f"iterations (gamma = {self.gamma}){tail}")


def _barycentric_multiplier(points: np.ndarray, h: np.ndarray, nodes: np.ndarray, simplex: np.ndarray,
                            gamma: float) -> np.ndarray:
    """Scaled multipliers for which the simplex vertices get their barycentric weights.

    Solves ``lam . (y_a - y_0) = log(b_a / b_0) + gamma (|y_a|^2 - |y_0|^2)``, a = 1..d,
    with ``y_a = (x - x_a) / h``. points: (k, d); simplex: (k, d+1). Returns (k, d).
    """
    verts = nodes[simplex]  # (k, d+1, d)
    y = (points[:, None, :] - verts) / h[:, None, None]
    t = np.transpose(verts[:, 1:, :] - verts[:, :1, :], (0, 2, 1))  # (k, d, d)
    lam_b = np.linalg.solve(t, (points - verts[:, 0, :])[..., None])[..., 0]  # (k, d)
    bary = np.clip(np.column_stack([1.0 - lam_b.sum(axis=1), lam_b]), 1e-300, None)
    a = y[:, 1:, :] - y[:, :1, :]  # (k, d, d)
    sq = np.sum(y**2, axis=2)
    rhs = np.log(bary[:, 1:] / bary[:, :1]) + gamma * (sq[:, 1:] - sq[:, :1])
    return np.ascontiguousarray(np.linalg.solve(a, rhs[..., None])[..., 0])


def _inside_hull(nbr_nodes: np.ndarray, x: np.ndarray) -> bool:
    """Whether ``x`` lies inside (or on) the convex hull of ``nbr_nodes``."""
    if nbr_nodes.shape[1] == 1:
        return bool(nbr_nodes.min() - 1e-12 <= x[0] <= nbr_nodes.max() + 1e-12)
    from scipy.spatial import Delaunay, QhullError

    try:
        return bool(Delaunay(nbr_nodes).find_simplex(x, tol=1e-12) >= 0)
    except QhullError:
        return False
