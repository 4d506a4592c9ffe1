"""The reduced, scaled Newton matrix ``S T^T K T S`` built from a fixed pattern, with the solver's
symbolic analysis kept.

The coupled tangent ``K`` (N, N) keeps one CSR structure for a whole run and the constraint
matrix ``T`` (N, nq) (:mod:`lmesim.solvers.constraints`: at most one entry per row, equal
to 1) changes only with the constraints. So the reduction is a fixed map from the entries
of ``K``'s pattern to the entries of the reduced matrix, in the arrays the linear solver
takes (PARDISO's symmetric types: the upper triangle in CSR, every diagonal entry stored;
SuperLU: CSC, symmetrically permuted by an ordering computed once). :class:`ReducedTangent`
builds that map and keeps the solver's analysis; :meth:`ReducedTangent.factorize` turns
the values of ``K`` into a :class:`ReducedFactor`, whose :meth:`~ReducedFactor.solve` is what
:func:`lmesim.solvers.newton.newton` calls when the tangent callable returns one.

``S = |diag(T^T K T)|^-1/2`` (zero diagonals count as 1) is the symmetric diagonal scaling
of the Newton solve (``solvers/newton.py``): it brings every diagonal entry to +-1, which the
pivoting needs (u-u entries about E h, T-T ones about rho c V / T: ten orders apart).
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp

from lmesim.core.errors import SolverError
from lmesim.solvers import linear
from lmesim.solvers.linear import (
    PARDISO_NONSYMMETRIC,
    PARDISO_SPD,
    PARDISO_SYMMETRIC_INDEFINITE,
    DirectSolver,
    LinearSolver,
    PardisoHandle,
    PardisoSolver,
    pardiso_available,
    superlu_factor,
)

log = logging.getLogger(__name__)

#: Largest relative residual ``|A x - b| / (|A| |x| + |b|)`` (inf-norms, of the scaled system)
#: accepted for a Newton direction; the same as the sparse-matrix path of ``newton``.
NEWTON_RESIDUAL_TOL = 1e-6

#: Iterative-refinement steps (in double precision) of a single-precision PARDISO factor.
SINGLE_REFINEMENT_STEPS = 3

#: Iterative-refinement steps of a double-precision PARDISO solve whose residual check fails.
#: PARDISO's own refinement (``iparm(8)``, 2 steps on every solve by default for the symmetric
#: indefinite type, each a further solve) is off: on the 9,866-unknown coupled tangent an
#: unrefined solve already has a relative residual of 1.6e-16 and changes the direction by 1e-14,
#: and takes 20-22 ms against 27-62 ms with them (docs/performance.md).
DOUBLE_REFINEMENT_STEPS = 2


def pattern_data(indptr: np.ndarray, indices: np.ndarray, matrix: sp.spmatrix) -> np.ndarray:
    """The values (nnz,) of ``matrix`` in the CSR structure (indptr, indices), for terms assembled
    as scipy matrices (a mass or convection matrix) that are to be added to pattern data.

    Raises ValueError when the matrix has a non-zero outside the structure (build the pattern
    as the union of the terms' structures).
    """
    n = len(indptr) - 1
    coo = sp.coo_matrix(matrix)
    if coo.shape != (n, n):
        raise ValueError(f"a {coo.shape} matrix for a pattern of {n} rows")
    pos = _positions(indptr, indices, coo.row, coo.col)
    bad = pos < 0
    if np.any(bad & (coo.data != 0.0)):
        raise ValueError(f"{int(np.count_nonzero(bad & (coo.data != 0.0)))} non-zero(s) outside the pattern")
    out = np.zeros(len(indices))
    np.add.at(out, pos[~bad], coo.data[~bad])
    return out


def _positions(indptr, indices, rows, cols) -> np.ndarray:
    """Position of each (row, col) in a CSR structure with sorted rows, -1 where it is not stored."""
    indptr = np.asarray(indptr, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    n = len(indptr) - 1
    row_of = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
    keys = row_of * n + indices
    if np.any(np.diff(keys) <= 0):
        order = np.argsort(keys, kind="stable")
    else:
        order = None
    sorted_keys = keys if order is None else keys[order]
    want = np.asarray(rows, dtype=np.int64) * n + np.asarray(cols, dtype=np.int64)
    at = np.minimum(np.searchsorted(sorted_keys, want), max(sorted_keys.size - 1, 0))
    found = sorted_keys[at] == want if sorted_keys.size else np.zeros(want.size, dtype=bool)
    pos = at if order is None else order[at]
    return np.where(found, pos, -1)


def _column_of_rows(T: sp.spmatrix, n_full: int) -> tuple[np.ndarray, int]:
    """(N,) reduced column of each full dof (-1: fixed) of a constraint matrix, and nq."""
    t = sp.csr_matrix(T)
    if t.shape[0] != n_full:
        raise ValueError(f"constraint matrix of {t.shape[0]} rows for a pattern of {n_full} dofs")
    t.sum_duplicates()
    t.eliminate_zeros()
    counts = np.diff(t.indptr)
    if np.any(counts > 1) or np.any(t.data != 1.0):
        raise ValueError("the constraint matrix must have at most one entry per row, equal to 1")
    col = np.full(n_full, -1, dtype=np.int64)
    col[counts == 1] = t.indices
    return col, int(t.shape[1])


def _compress(ri: np.ndarray, ci: np.ndarray, n: int, column_major: bool):
    """Unique (row, col) pairs plus every diagonal as a compressed structure.

    Returns (pointer, index, target, diag, row, col): the CSR (or CSC with ``column_major``)
    arrays, the position of each input pair, of each diagonal entry, and the row and column
    of every stored entry.
    """
    major, minor = (ci, ri) if column_major else (ri, ci)
    d = np.arange(n, dtype=np.int64)
    keys = np.concatenate([major * n + minor, d * n + d])
    uniq, inverse = np.unique(keys, return_inverse=True)
    maj, mnr = uniq // n, uniq % n
    pointer = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(maj, minlength=n), out=pointer[1:])
    target = inverse[: ri.size]
    diag = inverse[ri.size:]
    row, col = (mnr, maj) if column_major else (maj, mnr)
    return pointer, mnr, target, diag, row, col


class ReducedTangent:
    """The map from a fixed pattern of ``K`` to the reduced, scaled matrix ``S T^T K T S`` in the
    arrays of the linear solver, and the solver's symbolic analysis of it.

    Built once per (pattern, constraint matrix); :meth:`factorize` then costs a gather,
    a scaling and the numeric factorisation.

    Parameters
    ----------
    indptr, indices : the CSR structure of ``K`` (N + 1,), (nnz,), columns sorted in each row
    n_full : N
    T : (N, nq) constraint matrix (at most one entry per row, equal to 1)
    symmetric : ``K`` is symmetric. PARDISO then stores and factorises the upper triangle of
        the reduced matrix only (its symmetric types): each reduced entry ``(a, b)``, ``a <= b``,
        sums ``K_ij`` over ``i`` in ``a``, ``j`` in ``b`` from either triangle of ``K``, and
        the other entries are not read; SuperLU takes both triangles as given, in its
        symmetric mode. False: every entry is read and the whole matrix factorised (PARDISO
        type 11, SuperLU without symmetric mode), so an unsymmetric ``K`` is solved exactly
    definite : the symmetric reduced matrix is positive definite (PARDISO Cholesky, type 2);
        the coupled tangent is indefinite (type -2)
    solver : "direct" (PARDISO from :data:`lmesim.solvers.linear.PARDISO_MIN_UNKNOWNS`
        reduced unknowns on where MKL is installed, SuperLU below), "pardiso", "superlu", or
        a :class:`~lmesim.solvers.linear.LinearSolver`: a :class:`PardisoSolver` or
        :class:`DirectSolver` selects that backend (its ``symmetric`` must agree), any
        other (AMG) gets the scaled reduced matrix as a scipy CSR matrix at every factorisation
    ordering : PARDISO's ``iparm(2)`` (default :data:`lmesim.solvers.linear.PARDISO_ORDERING`)
    single : PARDISO in single precision, refined in double (at most
        :data:`SINGLE_REFINEMENT_STEPS` solves) to :data:`NEWTON_RESIDUAL_TOL`; a system
        the refinement does not bring there is factorised again in double

    The structure is fixed: :meth:`factorize` takes the values only; :meth:`factorize_matrix`
    refuses a scipy matrix of another structure (ValueError: build a new ReducedTangent).
    """

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, n_full: int, T: sp.spmatrix,
                 symmetric: bool = True, definite: bool = False, solver: str | LinearSolver = "direct",
                 ordering: int | None = None, single: bool = False):
        indptr = np.asarray(indptr, dtype=np.int64)
        indices = np.asarray(indices, dtype=np.int64)
        if indptr.shape != (n_full + 1,) or indptr[-1] != indices.size:
            raise ValueError(f"a CSR structure of {n_full} rows needs indptr ({n_full + 1},) ending at nnz")
        self.n_full = int(n_full)
        self.nnz_full = int(indices.size)
        self._indptr, self._indices = indptr, indices
        self.symmetric = bool(symmetric)
        self.definite = bool(definite)
        q_of, nq = _column_of_rows(T, self.n_full)
        self.n = nq
        self.backend = self._choose_backend(solver, nq)
        self._solver = solver if not isinstance(solver, str) else None
        rows = np.repeat(np.arange(self.n_full, dtype=np.int64), np.diff(indptr))
        qi, qj = q_of[rows], q_of[indices]
        keep = (qi >= 0) & (qj >= 0)
        #: only the upper triangle is stored (PARDISO's symmetric types); SuperLU and the generic
        #: path take both triangles as K gives them
        self.upper = self.symmetric and self.backend == "pardiso"
        if self.upper:
            keep &= qi <= qj
        src = np.flatnonzero(keep)
        qi, qj = qi[src], qj[src]
        # solver numbering: identity, or SuperLU's fill-reducing ordering of the reduced structure
        self.order = np.arange(nq)  # solver index -> reduced unknown q
        if self.backend == "superlu":
            self.order = self._superlu_ordering(qi, qj, nq)
        rank = np.empty(nq, dtype=np.int64)
        rank[self.order] = np.arange(nq)
        si, sj = rank[qi], rank[qj]
        if self.upper:  # upper triangle in solver numbering
            si, sj = np.minimum(si, sj), np.maximum(si, sj)
        pointer, index, target, self._diag, self._row, self._col = _compress(
            si, sj, nq, column_major=self.backend == "superlu")
        self.pointer, self.index = pointer, index
        self.nnz = int(index.size)
        # most reduced entries get one full entry: a gather, then the sums of the tied groups
        first = np.full(self.nnz, -1, dtype=np.int64)
        first[target[::-1]] = src[::-1]  # the first source of each target
        is_first = np.zeros(src.size, dtype=bool)
        is_first[np.unique(target, return_index=True)[1]] = True
        self._gather = np.maximum(first, 0)
        self._empty = np.flatnonzero(first < 0)  # diagonal entries no full entry reaches
        self._extra_src = src[~is_first]
        self._extra_dst = target[~is_first]
        self._handle: PardisoHandle | None = None
        self._double: PardisoHandle | None = None  # the fallback of a single-precision handle
        self.ordering = ordering
        self.single = bool(single) and self.backend == "pardiso"
        if self.backend == "pardiso":
            self._handle = PardisoHandle(pointer, index, self.matrix_type, ordering=ordering, single=self.single,
                                         refinement_steps=None if self.single else 0)

    # -- construction helpers --------------------------------------------------------------
    def _choose_backend(self, solver, nq: int) -> str:
        if isinstance(solver, str):
            if solver == "direct":
                if nq >= linear.PARDISO_MIN_UNKNOWNS and pardiso_available():
                    return "pardiso"
                return "superlu"
            if solver == "pardiso":
                if not pardiso_available():
                    raise ValueError("solver \"pardiso\" needs MKL PARDISO: pip install pypardiso")
                return "pardiso"
            if solver == "superlu":
                return "superlu"
            raise ValueError(f"unknown solver {solver!r}: use \"direct\", \"pardiso\", \"superlu\" or a LinearSolver")
        if isinstance(solver, PardisoSolver | DirectSolver):
            if solver.symmetric != self.symmetric:
                raise ValueError(f"the solver's symmetric = {solver.symmetric} contradicts the tangent's "
                                 f"symmetric = {self.symmetric}")
            if isinstance(solver, PardisoSolver):
                self.definite = solver.definite
                return "pardiso"
            return "superlu"
        if getattr(solver, "name", "") == "direct":  # make_solver("direct", None): chosen by size
            return self._choose_backend("direct", nq)
        return "generic"

    @property
    def matrix_type(self) -> int:
        if not self.symmetric:
            return PARDISO_NONSYMMETRIC
        return PARDISO_SPD if self.definite else PARDISO_SYMMETRIC_INDEFINITE

    def _superlu_ordering(self, qi, qj, nq) -> np.ndarray:
        """SuperLU's column ordering (MMD on A + A^T, postordered) of the reduced structure, once.

        Computed by factorising the structure with diagonally dominant values: the ordering
        depends on the structure only. Reusing it (and factorising with the natural
        ordering after) saves SuperLU's ordering at every Newton iteration: 35 % of the
        factorisation at 940 coupled unknowns, 9 % at 2,934 (docs/performance.md).
        """
        if nq == 0:
            return np.arange(0)
        a = sp.coo_matrix((-np.ones(qi.size), (qi, qj)), shape=(nq, nq)).tocsr()
        a = a + a.T
        a.setdiag(0.0)
        a.eliminate_zeros()
        a = (a + sp.diags(np.asarray(abs(a).sum(axis=1)).ravel() + 1.0)).tocsc()
        lu = superlu_factor(a, "MMD_AT_PLUS_A", True)
        return np.argsort(lu.perm_c)  # perm_c[j] is the position of column j

    def _double_handle(self) -> PardisoHandle:
        """A double-precision PARDISO handle on the same structure (the fallback of ``single``)."""
        if self._double is None:
            self._double = PardisoHandle(self.pointer, self.index, self.matrix_type, ordering=self.ordering,
                                         refinement_steps=0)
        return self._double

    # -- values ----------------------------------------------------------------------------
    def reduce(self, data: np.ndarray) -> np.ndarray:
        """The values (nnz,) of the unscaled reduced matrix ``T^T K T`` in the solver's arrays."""
        data = np.asarray(data, dtype=float)
        if data.shape != (self.nnz_full,):
            raise ValueError(f"{data.shape} values for a pattern of {self.nnz_full} entries: a structurally "
                             "different tangent needs a new ReducedTangent")
        out = data[self._gather]
        if self._empty.size:
            out[self._empty] = 0.0
        if self._extra_src.size:
            np.add.at(out, self._extra_dst, data[self._extra_src])
        return out

    def factorize(self, data: np.ndarray) -> ReducedFactor:
        """Reduce, scale and factorise the values ``data`` (nnz,) of ``K`` in the fixed structure.

        Raises :class:`SolverError` when the factorisation fails (a singular matrix).
        """
        return ReducedFactor(self, *self.scaled_values(data))

    def scaled_values(self, data: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(values (nnz,) of ``S T^T K T S`` in the solver's arrays, ``S`` (nq,) in solver numbering)."""
        reduced = self.reduce(data)
        d = np.abs(reduced[self._diag])
        scale = 1.0 / np.sqrt(np.where(d > 0.0, d, 1.0))
        reduced *= scale[self._row]
        reduced *= scale[self._col]
        return reduced, scale

    def factorize_matrix(self, matrix: sp.spmatrix) -> ReducedFactor:
        """:meth:`factorize` of a scipy matrix, which must have exactly this structure."""
        m = sp.csr_matrix(matrix)
        if not m.has_sorted_indices:
            m = m.sorted_indices()
        same = (m.shape == (self.n_full, self.n_full) and m.indices.size == self.nnz_full
                and np.array_equal(m.indptr, self._indptr) and np.array_equal(m.indices, self._indices))
        if not same:
            raise ValueError("the matrix's structure differs from the one this ReducedTangent was built for: "
                             "build a new ReducedTangent (the solver's analysis belongs to the structure)")
        return self.factorize(m.data)

    def scaled_matrix(self, values: np.ndarray) -> sp.csr_matrix:
        """Full (nq, nq) CSR matrix in reduced numbering from values in the solver's arrays."""
        r = self.order[self._row]
        c = self.order[self._col]
        if self.upper:
            off = self._row != self._col
            r, c = np.concatenate([r, c[off]]), np.concatenate([c, r[off]])
            values = np.concatenate([values, values[off]])
        return sp.csr_matrix((values, (r, c)), shape=(self.n, self.n))


class ReducedFactor:
    """One factorised reduced tangent; :meth:`solve` is what Newton calls.

    Attributes
    ----------
    scale : (nq,) the scaling ``S`` in reduced numbering
    matrix : the unscaled reduced matrix ``T^T K T`` (nq, nq) as scipy CSR (both triangles, reduced
        numbering), built on use, for checks and tests
    scaled : ``S T^T K T S`` the same way

    A PARDISO factor lives in its :class:`ReducedTangent`'s handle, which holds one
    factorisation: solving with a factor after a later :meth:`ReducedTangent.factorize` is a
    RuntimeError (Newton solves with each factor before it assembles the next).
    """

    def __init__(self, reduced: ReducedTangent, values: np.ndarray, scale: np.ndarray):
        self._r = reduced
        self._values = values  # scaled, in the solver's arrays (kept: PARDISO's refinement reads them)
        self._s = scale  # solver numbering
        self.scale = np.empty_like(scale)
        self.scale[reduced.order] = scale
        self._norm: float | None = None
        self._upper_csr: sp.csr_matrix | None = None
        self._handle: PardisoHandle | None = None
        self._generation = 0
        self._lu = None
        self._generic = None
        self._generic_matrix = None
        if reduced.backend == "pardiso":
            self._handle = reduced._handle
            self._generation = self._handle.factorize(values)
        elif reduced.backend == "superlu":
            a = sp.csc_matrix((values, reduced.index, reduced.pointer), shape=(reduced.n, reduced.n))
            self._lu = superlu_factor(a, "NATURAL", reduced.symmetric)
        else:
            self._generic_matrix = reduced.scaled_matrix(values)
            self._generic = reduced._solver.factorize(self._generic_matrix)

    # -- products with the stored arrays -----------------------------------------------------
    def _matvec(self, x: np.ndarray) -> np.ndarray:
        """Scaled matrix times x in solver numbering (``U x + U^T x - D x`` from an upper triangle)."""
        r = self._r
        if r.backend == "generic":
            return self._generic_matrix @ x
        if r.backend == "superlu":
            return sp.csc_matrix((self._values, r.index, r.pointer), shape=(r.n, r.n)) @ x
        if self._upper_csr is None:  # built once per factor: the values do not change
            self._upper_csr = sp.csr_matrix((self._values, r.index, r.pointer), shape=(r.n, r.n))
        u = self._upper_csr
        if not r.upper:
            return u @ x
        d = self._values[r._diag]
        return u @ x + u.T @ x - (d[:, None] * x if x.ndim == 2 else d * x)

    def _inf_norm(self) -> float:
        """``|A|_inf`` of the scaled matrix (largest absolute row sum)."""
        if self._norm is None:
            r = self._r
            if r.backend == "generic":
                rows = np.asarray(abs(self._generic_matrix).sum(axis=1)).ravel()
            else:
                a = np.abs(self._values)
                rows = np.bincount(r._row, a, minlength=r.n)
                if r.upper:
                    rows += np.bincount(r._col, a, minlength=r.n) - a[r._diag]
            self._norm = float(rows.max(initial=0.0))
        return self._norm

    def _relative_residual(self, b: np.ndarray, y: np.ndarray, tol: float | None = None) -> tuple[float, np.ndarray]:
        """``|b - A y| / (|A| |y| + |b|)`` (inf-norms) and the residual.

        With ``tol``, ``|A|_inf`` is first bounded below by 1 (the scaled matrix has a unit
        diagonal, so its row sums are at least 1): a residual that passes with the bound passes
        with the norm, and the norm (two sums over the factor's entries) is computed only when
        it does not.
        """
        res = b - self._matvec(y)
        err = float(np.abs(res).max(initial=0.0))
        y_max, b_max = float(np.abs(y).max(initial=0.0)), float(np.abs(b).max(initial=0.0))
        if tol is not None and self._norm is None and err <= tol * (y_max + b_max):
            return (err / (y_max + b_max) if y_max + b_max > 0.0 else err), res
        scale = self._inf_norm() * y_max + b_max
        return (err / scale if scale > 0.0 else err), res

    # -- solve -------------------------------------------------------------------------------
    def _raw_solve(self, b: np.ndarray) -> np.ndarray:
        if self._handle is not None:
            if self._handle.generation != self._generation:
                raise RuntimeError("this ReducedFactor was replaced by a later factorize() of the same "
                                   "ReducedTangent (PARDISO holds one factorisation)")
            return self._handle.solve(b)
        if self._lu is not None:
            return self._lu.solve(b)
        return self._generic.solve(b)

    def solve(self, rhs: np.ndarray, what: str = "Newton solve", tol: float = NEWTON_RESIDUAL_TOL) -> np.ndarray:
        """``x`` (nq,) or (nq, k) with ``T^T K T x = rhs`` (unscaled in, unscaled out, reduced numbering),
        checked as :func:`~lmesim.solvers.linear.checked_solve` does: finite, and the relative
        residual of the scaled system at most ``tol``.

        Raises :class:`SolverError` naming ``what`` when the solve fails or the check does.
        """
        r = self._r
        rhs = np.asarray(rhs, dtype=float)
        sv = self._s[:, None] if rhs.ndim == 2 else self._s
        b = sv * rhs[r.order]  # scaled, solver numbering
        try:
            y = self._raw_solve(b)
            if self._handle is not None and self._handle.single:
                y = self._refine(b, y, tol)
        except SolverError as exc:
            raise SolverError(f"{what}: {exc}") from None
        if not np.all(np.isfinite(y)):
            raise SolverError(f"{what}: the solution is not finite (singular or ill-posed system)")
        err, res = self._relative_residual(b, y, tol)
        if err > tol and self._handle is not None and not self._handle.single:
            for _ in range(DOUBLE_REFINEMENT_STEPS):  # PARDISO refines no solve itself (iparm(8) = 0)
                y = y + self._raw_solve(res)
                err, res = self._relative_residual(b, y, tol)
                if not np.isfinite(err) or err <= tol:
                    break
            if not np.all(np.isfinite(y)):
                raise SolverError(f"{what}: the refined solution is not finite (singular or ill-posed system)")
        if not err <= tol:  # NaN fails too
            raise SolverError(f"{what}: linear solve residual {err:.2e} (relative) exceeds {tol:g}: "
                              "the system is singular or too ill-conditioned")
        x = np.empty_like(y)
        x[r.order] = sv * y
        return x

    def _refine(self, b: np.ndarray, y: np.ndarray, tol: float) -> np.ndarray:
        """Iterative refinement of a single-precision solve in double; a double factorisation if it stalls."""
        err, res = self._relative_residual(b, y)
        for _ in range(SINGLE_REFINEMENT_STEPS):
            if not np.isfinite(err) or err <= 0.01 * tol:
                break
            y = y + self._raw_solve(res)
            err, res = self._relative_residual(b, y)
        if np.isfinite(err) and err <= tol:
            return y
        log.debug("single-precision PARDISO refined to %.2e only: factorising in double", err)
        self._handle = self._r._double_handle()
        self._generation = self._handle.factorize(self._values)
        return self._raw_solve(b)

    @property
    def scaled(self) -> sp.csr_matrix:
        return self._r.scaled_matrix(self._values)

    @property
    def matrix(self) -> sp.csr_matrix:
        r = self._r
        return r.scaled_matrix(self._values / (self._s[r._row] * self._s[r._col]))
