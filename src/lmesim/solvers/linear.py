"""Linear solvers behind one interface, with a residual check on every solve.

A :class:`LinearSolver` factorises a sparse matrix once and solves for as many
right-hand sides as needed; :func:`checked_solve` verifies each solution (finite,
relative residual below a tolerance) so that a singular or ill-conditioned system
fails with a :class:`~lmesim.core.errors.SolverError` instead of returning
displacements of 1e11 m. :func:`null_modes` names the rigid modes (or the uniform
temperature) that the constraints leave free, before anything is factorised.

Three solvers implement the interface: :class:`DirectSolver` (SuperLU),
:class:`PardisoSolver` (MKL PARDISO, the direct solver wherever MKL is installed: 2-5x
faster, multithreaded) and :class:`AMGSolver` (pyamg smoothed aggregation preconditioning
CG, or BiCGStab/GMRES for non-symmetric matrices). :func:`make_solver` picks one by name, ``"auto"`` by size:
direct below :data:`AUTO_AMG_MIN_UNKNOWNS` unknowns or for indefinite matrices, AMG
above (the crossover measured in docs/performance.md, "Linear solvers").

Dirichlet values are imposed on nodal coefficients by elimination
(:mod:`lmesim.solvers.constraints`). LME shape functions have the weak
Kronecker-delta property on the boundary of conv X (property 3.1), so a boundary
node's coefficient is the field value there.
"""

from __future__ import annotations

import logging
import os
import weakref
from collections.abc import Mapping
from typing import Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lmesim.core.errors import SolverError

log = logging.getLogger(__name__)

#: Largest accepted relative residual ``|A x - b| / (|A| |x| + |b|)`` of a linear solve.
RESIDUAL_TOL = 1e-8


class Factorization(Protocol):
    """A factorised matrix."""

    def solve(self, rhs: np.ndarray) -> np.ndarray:  # (N,) or (N, k) -> same shape
        ...


class LinearSolver(Protocol):
    """Factorises sparse matrices; swap it for an iterative solver without touching the callers."""

    name: str

    def factorize(self, matrix: sp.spmatrix) -> Factorization:
        ...


class _SuperLU:
    def __init__(self, lu):
        self._lu = lu

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return self._lu.solve(rhs)


class DirectSolver:
    """SuperLU with a symmetric minimum-degree ordering (our matrices are structurally symmetric).

    symmetric : the matrix is symmetric (or nearly so): SuperLU's symmetric mode, diagonal
        pivots preferred (threshold 0.1): 30 % less fill and a 3-5x faster factorisation
        than the default COLAMD (docs/performance.md). False: plain threshold partial
        pivoting (threshold 1, no symmetric mode) on the same ordering of ``A + A^T``, for
        tangents that are only structurally symmetric. Both are a full LU of the matrix as
        given: the flag chooses the pivoting, it never symmetrises.
    """

    name = "superlu"

    def __init__(self, symmetric: bool = True):
        self.symmetric = symmetric

    @property
    def options(self) -> dict:
        """The keyword arguments of ``scipy.sparse.linalg.splu`` (its ``permc_spec`` apart)."""
        return superlu_options(self.symmetric)

    def factorize(self, matrix: sp.spmatrix) -> Factorization:
        return _SuperLU(superlu_factor(sp.csc_matrix(matrix), "MMD_AT_PLUS_A", self.symmetric))


def superlu_options(symmetric: bool) -> dict:
    """splu's pivoting options for a symmetric (diagonal pivots preferred) or an unsymmetric matrix."""
    if symmetric:
        return {"diag_pivot_thresh": 0.1, "options": {"SymmetricMode": True}}
    return {"diag_pivot_thresh": 1.0, "options": {"SymmetricMode": False}}


def superlu_factor(matrix: sp.csc_matrix, permc_spec: str, symmetric: bool):
    """``splu`` with the pivoting of :func:`superlu_options`; a singular matrix is a :class:`SolverError`."""
    try:
        return spla.splu(matrix, permc_spec=permc_spec, **superlu_options(symmetric))
    except RuntimeError as exc:
        raise SolverError(f"singular system ({exc}); is the body held against rigid motion "
                          "and is its temperature level fixed?") from None


class _Pardiso:
    """One MKL PARDISO factorisation (its memory is released with the object)."""

    def __init__(self, handle, matrix: sp.csr_matrix):
        self._handle = handle
        self._a = matrix  # the matrix as factorised (upper triangle for the symmetric types)
        self._release = weakref.finalize(self, handle.free_memory, True)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        from pypardiso.pardiso_wrapper import PyPardisoError

        try:
            return self._handle.solve(self._a, np.asarray(rhs, dtype=float))
        except PyPardisoError as exc:
            raise SolverError(f"PARDISO solve failed ({exc})") from None


#: PARDISO's matrix types: real symmetric positive definite, real symmetric indefinite
#: (Bunch-Kaufman pivoting), real non-symmetric.
PARDISO_SPD, PARDISO_SYMMETRIC_INDEFINITE, PARDISO_NONSYMMETRIC = 2, -2, 11


def pardiso_available() -> bool:
    """Whether MKL PARDISO (the ``pypardiso`` package and its ``mkl`` runtime) can be loaded."""
    global _PARDISO_AVAILABLE
    if _PARDISO_AVAILABLE is None:
        try:
            import pypardiso

            probe = pypardiso.PyPardisoSolver()  # finds and loads libmkl_rt
            # its search runs ldconfig (0.2 s); later handles load the library found by name
            os.environ.setdefault("PYPARDISO_MKL_RT", probe.libmkl._name)
            _PARDISO_AVAILABLE = True
        except (ImportError, OSError) as exc:
            log.debug("MKL PARDISO not available (%s); the direct solver is SuperLU", exc)
            _PARDISO_AVAILABLE = False
    return _PARDISO_AVAILABLE


_PARDISO_AVAILABLE: bool | None = None


class PardisoSolver:
    """MKL PARDISO (through pypardiso): a multithreaded supernodal direct solver.

    On the coupled u-T tangent of 9,900 unknowns (benchmarks/bench_coupled.py) it
    factorises in 0.29 s against SuperLU's 0.53 s, and its symmetric types store and
    factorise only the upper triangle (docs/performance.md, "Direct solvers").

    Parameters
    ----------
    symmetric : the matrix is symmetric: its upper triangle is factorised, as positive
        definite (Cholesky) when ``definite`` and as indefinite (Bunch-Kaufman) otherwise
    definite : the symmetric matrix is positive definite (conduction, elasticity)
    """

    name = "pardiso"

    def __init__(self, symmetric: bool = True, definite: bool = True):
        self.symmetric = symmetric
        self.definite = definite

    @property
    def matrix_type(self) -> int:
        if not self.symmetric:
            return PARDISO_NONSYMMETRIC
        return PARDISO_SPD if self.definite else PARDISO_SYMMETRIC_INDEFINITE

    def factorize(self, matrix: sp.spmatrix) -> Factorization:
        import pypardiso
        from pypardiso.pardiso_wrapper import PyPardisoError

        pardiso_available()  # remembers where libmkl_rt is
        n = matrix.shape[0]
        coo = (sp.triu(matrix) if self.symmetric else sp.coo_matrix(matrix)).tocoo()
        # PARDISO wants every diagonal entry stored (zeros too) and no empty row
        diag = np.arange(n)
        a = sp.csr_matrix((np.concatenate([coo.data, np.zeros(n)]),
                           (np.concatenate([coo.row, diag]), np.concatenate([coo.col, diag]))), shape=(n, n))
        a.sum_duplicates()
        a.sort_indices()
        handle = pypardiso.PyPardisoSolver(mtype=self.matrix_type)
        try:
            handle.factorize(a)
        except PyPardisoError as exc:
            handle.free_memory(everything=True)
            raise SolverError(f"singular system (PARDISO: {exc}); is the body held against rigid motion "
                              "and is its temperature level fixed?") from None
        return _Pardiso(handle, a)


#: PARDISO's fill-reducing ordering for :class:`PardisoHandle`, ``iparm(2)``: 0 minimum degree,
#: 2 METIS, 3 parallel (OpenMP) METIS (MKL's default, what pypardiso and :class:`PardisoSolver`
#: use). On the coupled u-T tangent of 9,802 unknowns minimum degree needs 2,587 Mflop against
#: 2,915 for either METIS (the same ordering; the parallel one only analyses faster) and
#: factorises 10-15 % faster (benchmarks/bench_newton_iteration.py, docs/performance.md
#: "Newton iteration (issue 15)"); its analysis is cheaper too, and it is made once anyway.
PARDISO_ORDERING = 0


def _mkl_pardiso():
    """``(pardiso, pardisoinit)`` of MKL with untyped pointer arguments (loaded once)."""
    global _MKL_FUNCTIONS
    if _MKL_FUNCTIONS is None:
        import ctypes

        if not pardiso_available():
            raise SolverError("MKL PARDISO is not available: pip install pypardiso")
        import pypardiso

        lib = ctypes.CDLL(pypardiso.PyPardisoSolver().libmkl._name)  # its own handle: our argtypes
        pardiso, init = lib.pardiso, lib.pardisoinit
        pardiso.argtypes = [ctypes.c_void_p] * 16
        pardiso.restype = None
        init.argtypes = [ctypes.c_void_p] * 3
        init.restype = None
        _MKL_FUNCTIONS = (pardiso, init)
    return _MKL_FUNCTIONS


_MKL_FUNCTIONS = None


def _pardiso_call(pt, mtype, phase, n, a, ia, ja, iparm, b, x) -> int:
    """One ``pardiso`` call (maxfct = mnum = 1, no user permutation, silent); returns its error code."""
    import ctypes

    pardiso, _ = _mkl_pardiso()
    nrhs = 1 if b.ndim == 1 else b.shape[1]
    ints = (ctypes.c_int32 * 8)(1, 1, mtype, phase, n, nrhs, 0, 0)  # maxfct mnum mtype phase n nrhs msglvl error
    at = ctypes.addressof(ints)
    w = ctypes.sizeof(ctypes.c_int32)
    pardiso(pt.ctypes.data, at, at + w, at + 2 * w, at + 3 * w, at + 4 * w, a.ctypes.data, ia.ctypes.data,
            ja.ctypes.data, None, at + 5 * w, iparm.ctypes.data, at + 6 * w, b.ctypes.data, x.ctypes.data, at + 7 * w)
    return int(ints[7])


def _pardiso_release(pt, mtype, iparm) -> None:
    one = np.zeros(1)
    _pardiso_call(pt, mtype, -1, 0, one, np.zeros(2, np.int32), np.zeros(1, np.int32), iparm, one, one.copy())


class PardisoHandle:
    """MKL PARDISO on one fixed CSR structure: the symbolic analysis (ordering, phase 11) once,
    then any number of numeric factorisations (phase 22) and solves (phase 33).

    pypardiso's ``factorize`` re-analyses the matrix at every call and its ``solve`` compares
    the whole matrix with the factorised copy; this calls MKL directly with the structure
    converted to int32 once (zero-based, ``iparm(35) = 1``).

    Parameters
    ----------
    indptr, indices : the CSR structure as PARDISO takes it: columns sorted within each row,
        every diagonal entry stored and, for the symmetric types, the upper triangle only
    matrix_type : :data:`PARDISO_SPD`, :data:`PARDISO_SYMMETRIC_INDEFINITE` or :data:`PARDISO_NONSYMMETRIC`
    ordering : ``iparm(2)``, :data:`PARDISO_ORDERING` by default
    single : factorise and solve in single precision (``iparm(28) = 1``; half the factor's memory
        and about 40 % less factorisation time here; the caller refines in double)
    refinement_steps : ``iparm(8)``, PARDISO's iterative refinement steps per solve (None: MKL's
        default, 2 for the symmetric indefinite type, each a further solve and product); 0 for a
        caller that checks each solve's residual and refines only where it is needed

    The analysis is made by the first :meth:`factorize` (phase 12), from its values: for the
    symmetric types it depends on the structure only; for the nonsymmetric type MKL's default
    matching and scaling (``iparm(11)``, ``iparm(13)``) are computed from those values and
    reused for later ones, which stays correct (they are a permutation and a scaling) but may
    pivot worse if the values change a lot: :meth:`analyse` redoes it. The handle holds one
    factorisation at a time: :attr:`generation` counts them, and the values of the latest
    are kept for the solves (PARDISO's iterative refinement reads them).
    """

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, matrix_type: int,
                 ordering: int | None = None, single: bool = False, refinement_steps: int | None = None):
        n = len(indptr) - 1
        ia = np.ascontiguousarray(indptr, dtype=np.int32)
        ja = np.ascontiguousarray(indices, dtype=np.int32)
        if n < 1 or ia[0] != 0 or ia[-1] != ja.size:
            raise ValueError("PARDISO needs a non-empty CSR structure")
        rows = np.repeat(np.arange(n, dtype=np.int32), np.diff(ia))
        same_row = rows[1:] == rows[:-1]
        if np.any(ja[1:][same_row] <= ja[:-1][same_row]):
            raise ValueError("PARDISO needs sorted, unique column indices in every row")
        if matrix_type != PARDISO_NONSYMMETRIC and np.any(ja < rows):
            raise ValueError("the symmetric PARDISO types take the upper triangle only")
        if np.count_nonzero(ja == rows) != n:
            raise ValueError("PARDISO needs every diagonal entry stored (zeros too)")
        _, init = _mkl_pardiso()
        self.n, self.nnz = n, ja.size
        self.matrix_type = int(matrix_type)
        self.single = bool(single)
        self._dtype = np.float32 if single else np.float64
        self._ia, self._ja = ia, ja
        self._pt = np.zeros(64, dtype=np.int64)
        self._iparm = np.zeros(64, dtype=np.int32)
        import ctypes

        mtype = ctypes.c_int32(self.matrix_type)
        init(self._pt.ctypes.data, ctypes.addressof(mtype), self._iparm.ctypes.data)
        self._iparm[0] = 1  # the values below, not the defaults
        self._iparm[1] = PARDISO_ORDERING if ordering is None else int(ordering)
        self._iparm[27] = int(self.single)
        if refinement_steps is not None:
            self._iparm[7] = int(refinement_steps)
        self._iparm[34] = 1  # zero-based ia, ja
        self._analysed = False
        self._a: np.ndarray | None = None
        self.generation = 0
        self._release = weakref.finalize(self, _pardiso_release, self._pt, self.matrix_type, self._iparm)

    @property
    def analysed(self) -> bool:
        return self._analysed

    def iparm(self, i: int) -> int:
        """``iparm(i)`` (one-based, as MKL's documentation numbers them): e.g. 18, the factor's
        non-zeros, 19 its Mflop, 14 the perturbed pivots, 22/23 the inertia."""
        return int(self._iparm[i - 1])

    def analyse(self, data: np.ndarray) -> None:
        """Redo the symbolic analysis (phase 11) with these values."""
        self._run(11, self._values(data), None)
        self._analysed = True

    def factorize(self, data: np.ndarray) -> int:
        """Numeric factorisation of the values ``data`` (nnz,) in this structure (phase 22; 12 the first
        time). Returns the new :attr:`generation`.

        Raises :class:`SolverError` when PARDISO fails (a zero pivot of the definite type, memory).
        """
        a = self._values(data)
        self._run(22 if self._analysed else 12, a, None)
        self._analysed = True
        self._a = a
        self.generation += 1
        return self.generation

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solve with the latest factorisation; rhs (n,) or (n, k), returns float64 of the same shape."""
        if self._a is None:
            raise RuntimeError("PardisoHandle.solve before factorize")
        b = np.asfortranarray(rhs, dtype=self._dtype)
        if b.shape[0] != self.n:
            raise ValueError(f"right-hand side of {b.shape[0]} rows for a matrix of {self.n}")
        x = np.zeros_like(b)
        self._run(33, self._a, b, x)
        return np.ascontiguousarray(x, dtype=float)

    def _values(self, data: np.ndarray) -> np.ndarray:
        a = np.ascontiguousarray(data, dtype=self._dtype)
        if a.shape != (self.nnz,):
            raise ValueError(f"{a.shape} values for a structure of {self.nnz} entries")
        return a

    def _run(self, phase: int, a: np.ndarray, b: np.ndarray | None, x: np.ndarray | None = None) -> None:
        if b is None:
            b = x = np.zeros(1, dtype=self._dtype)
        err = _pardiso_call(self._pt, self.matrix_type, phase, self.n, a, self._ia, self._ja, self._iparm, b, x)
        if err:
            if phase != 33:
                self._a = None
                self.generation += 1  # a failed factorisation leaves no usable factor
            raise SolverError(f"singular system (PARDISO error {err} in phase {phase}); is the body held "
                              "against rigid motion and is its temperature level fixed?")

    def free(self) -> None:
        """Release MKL's memory now (it is released with the object otherwise)."""
        self._a = None
        self._release()


#: "direct" uses PARDISO from this many unknowns on: below it SuperLU is faster, PARDISO's
#: symbolic analysis and call overhead costing more than its factorisation saves (coupled
#: u-T tangent, benchmarks/bench_coupled.py: 0.016 s against 0.025 s at 960 unknowns, 0.064 s
#: against 0.053 s at 2,970;
#: docs/performance.md, "Direct solvers").
PARDISO_MIN_UNKNOWNS = 2_500


class _DirectBySize:
    """"direct" for matrices of sizes not known in advance (Newton tangents): chosen per matrix."""

    name = "direct"

    def __init__(self, symmetric: bool, definite: bool):
        self.symmetric = symmetric
        self.definite = definite

    def factorize(self, matrix: sp.spmatrix) -> Factorization:
        return direct_solver(matrix.shape[0], self.symmetric, self.definite).factorize(matrix)


def direct_solver(n_unknowns: int | None = None, symmetric: bool = True, definite: bool = True,
                  reused: bool = False) -> LinearSolver:
    """The fastest direct solver installed for ``n_unknowns`` unknowns.

    :class:`PardisoSolver` from :data:`PARDISO_MIN_UNKNOWNS` unknowns on where MKL is
    installed, :class:`DirectSolver` (SuperLU) otherwise. With ``n_unknowns=None`` the
    choice is made for each matrix factorised. A ``reused`` matrix (a time-step matrix,
    factorised once and solved every step) keeps SuperLU: its triangular solves cost
    about half of PARDISO's on 2 threads (0.029 s against 0.041-0.064 s at 9,900 unknowns,
    benchmarks/bench_coupled.py), which outweighs the faster factorisation within a few tens of steps.
    """
    if reused:
        return DirectSolver(symmetric=symmetric)
    if n_unknowns is None:
        return _DirectBySize(symmetric, definite)
    if n_unknowns >= PARDISO_MIN_UNKNOWNS and pardiso_available():
        return PardisoSolver(symmetric=symmetric, definite=definite)
    return DirectSolver(symmetric=symmetric)


#: Default relative residual ``|A x - b|_2 / |b|_2`` at which the AMG-preconditioned Krylov
#: iteration stops. 1e-10 leaves the solution within about 1e-12 (relative) of SuperLU's on
#: the conduction and elasticity matrices of benchmarks/bench_solvers.py, far inside
#: :data:`RESIDUAL_TOL` of :func:`checked_solve`.
AMG_TOL = 1e-10

#: Krylov iterations before an AMG solve gives up (smoothed aggregation takes 25-45 here).
AMG_MAX_ITERATIONS = 500

#: Unknowns of the coarsest level, solved directly (pyamg's default of 10 adds levels that cost
#: more in Python overhead than they save).
AMG_MAX_COARSE = 500

#: ``"auto"`` picks AMG from this many unknowns (of the reduced system) on, SuperLU below:
#: the measured crossover of setup + one solve, 5e3-1.7e4 unknowns for conduction and
#: 1e4-3.4e4 for elasticity (docs/performance.md, "Linear solvers").
AUTO_AMG_MIN_UNKNOWNS = 20_000

#: The same for a matrix solved many times (the step matrix of a transient): a SuperLU solve
#: costs 3-20x less than an AMG-CG one at 1.7e4 unknowns, so direct stays cheaper until its
#: fill (3 GB at 1.7e5 unknowns, one factorisation per cached step size) is the limit.
AUTO_AMG_MIN_UNKNOWNS_REUSED = 100_000

LINEAR_SOLVERS = ("auto", "direct", "superlu", "pardiso", "amg")


class _AMGFactorization:
    """A smoothed-aggregation hierarchy and its Krylov method; remembers the last solution.

    The last solution is the next initial guess: in a time-stepping loop the new field is
    close to the old one, so the iteration starts with a small residual.
    """

    def __init__(self, matrix: sp.csr_matrix, hierarchy, symmetric: bool, tol: float, maxiter: int):
        self._a = matrix
        self._m = hierarchy.aspreconditioner(cycle="V")
        self.levels = len(hierarchy.levels)
        self.symmetric = symmetric
        self.tol = tol
        self.maxiter = maxiter
        self.iterations = 0  # of the last solve (the largest over columns)
        self._last: np.ndarray | None = None

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        rhs = np.asarray(rhs, dtype=float)
        if rhs.ndim == 2:
            return np.column_stack([self._solve(rhs[:, j], guess=False) for j in range(rhs.shape[1])])
        return self._solve(rhs, guess=True)

    def _solve(self, b: np.ndarray, guess: bool) -> np.ndarray:
        b_norm = float(np.linalg.norm(b))
        if b_norm == 0.0:
            return np.zeros_like(b)
        x0 = self._last if guess and self._last is not None else None
        count = [0]

        def tick(_):
            count[0] += 1

        if self.symmetric:
            methods = [("CG", spla.cg, {})]
        else:  # BiCGStab is cheaper per iteration; GMRES does not break down
            methods = [("BiCGStab", spla.bicgstab, {}), ("GMRES", spla.gmres, {"restart": 50})]
        rel = float("inf")
        for name, method, extra in methods:
            count[0] = 0
            x, _ = method(self._a, b, x0=x0, rtol=self.tol, atol=0.0, maxiter=self.maxiter, M=self._m,
                          callback=tick, **extra)
            rel = float(np.linalg.norm(self._a @ x - b)) / b_norm if np.all(np.isfinite(x)) else float("inf")
            # the methods stop on a recurrence residual that drifts from the true one; allow for it
            if rel <= 10.0 * self.tol:
                self.iterations = count[0]
                if guess:
                    self._last = x
                return x
            log.debug("AMG-preconditioned %s stopped at relative residual %.2e after %d iterations",
                      name, rel, count[0])
        raise SolverError(f"the AMG-preconditioned {' and '.join(m[0] for m in methods)} iteration did not "
                          f"converge (relative residual {rel:.2e} > amg_tol = {self.tol:g} after at most "
                          f"{self.maxiter} iterations): set [solver] linear_solver = \"direct\"")


class AMGSolver:
    """pyamg smoothed aggregation preconditioning CG (symmetric) or BiCGStab/GMRES (non-symmetric).

    Parameters
    ----------
    symmetric : the matrices are symmetric positive definite (conduction, elasticity with
        the symmetric or no gradient correction): CG; otherwise (the test-side
        correction, Petrov-Galerkin) BiCGStab, then GMRES if BiCGStab stalls
    tol : relative residual ``|A x - b|_2 / |b|_2`` to reach
    maxiter : Krylov iterations before a :class:`SolverError`

    ``factorize(matrix, near_null=B)`` takes the near-null space ``B`` (n, k) of the
    matrix: the rigid motions on the unknowns for elasticity (default: constants, right
    for conduction). The "factorisation" is the multigrid hierarchy; its ``solve``
    raises :class:`SolverError` when the iteration does not converge
    (:func:`checked_solve` adds the problem's name).
    """

    name = "amg"
    accepts_near_null = True

    def __init__(self, symmetric: bool = True, tol: float = AMG_TOL, maxiter: int = AMG_MAX_ITERATIONS):
        self.symmetric = symmetric
        self.tol = tol
        self.maxiter = maxiter

    def factorize(self, matrix: sp.spmatrix, near_null: np.ndarray | None = None) -> Factorization:
        import pyamg  # here: its imports cost 0.2 s, paid only by the systems that use it

        a = sp.csr_matrix(matrix)
        b = None if near_null is None else np.ascontiguousarray(np.asarray(near_null, float).reshape(a.shape[0], -1))
        if b is not None:
            b = b[:, np.abs(b).max(axis=0) > 0.0]  # modes the constraints remove entirely carry nothing
            b = b if b.shape[1] else None
        hierarchy = pyamg.smoothed_aggregation_solver(
            a, B=b, symmetry="symmetric" if self.symmetric else "nonsymmetric",
            max_coarse=AMG_MAX_COARSE)
        return _AMGFactorization(a, hierarchy, self.symmetric, self.tol, self.maxiter)


def make_solver(name: str = "auto", n_unknowns: int | None = None, symmetric: bool = True, definite: bool = True,
                tol: float = AMG_TOL, reused: bool = False) -> LinearSolver:
    """The linear solver called ``name`` for a system of ``n_unknowns`` unknowns.

    Parameters
    ----------
    name : "direct" (:func:`direct_solver`: PARDISO from :data:`PARDISO_MIN_UNKNOWNS`
        unknowns on where MKL is installed, else SuperLU),
        "superlu" (:class:`DirectSolver`), "pardiso" (:class:`PardisoSolver`), "amg"
        (:class:`AMGSolver`) or "auto": AMG for a definite matrix of at least
        :data:`AUTO_AMG_MIN_UNKNOWNS` unknowns, direct otherwise
    n_unknowns : size of the system to be factorised (after the constraints); None when it is
        not known in advance: "direct" then chooses for each matrix, "auto" is direct
    symmetric : the matrix is symmetric (CG, a symmetric PARDISO type) rather than only
        structurally so
    definite : the matrix is positive definite; an indefinite one (a coupled u-T
        tangent, a saddle point) always gets the direct solver from "auto"
    tol : the AMG relative residual (``[solver] amg_tol``)
    reused : the matrix is solved for many right-hand sides (time steps): "auto" keeps the
        direct solver up to :data:`AUTO_AMG_MIN_UNKNOWNS_REUSED` unknowns, and "direct" is
        SuperLU (see :func:`direct_solver`)

    Raises
    ------
    ValueError
        for an unknown name, or "pardiso" where MKL PARDISO cannot be loaded.
    """
    if name not in LINEAR_SOLVERS:
        raise ValueError(f"unknown linear solver {name!r}: use one of {', '.join(LINEAR_SOLVERS)}")
    if name == "auto":
        threshold = AUTO_AMG_MIN_UNKNOWNS_REUSED if reused else AUTO_AMG_MIN_UNKNOWNS
        name = "amg" if definite and n_unknowns is not None and n_unknowns >= threshold else "direct"
    if name == "direct":
        return direct_solver(n_unknowns, symmetric=symmetric, definite=definite, reused=reused)
    if name == "superlu":
        return DirectSolver(symmetric=symmetric)
    if name == "pardiso":
        if not pardiso_available():
            raise ValueError("linear_solver = \"pardiso\" needs MKL PARDISO: pip install pypardiso "
                             "(x86-64 Linux and Windows)")
        return PardisoSolver(symmetric=symmetric, definite=definite)
    return AMGSolver(symmetric=symmetric and definite, tol=tol)


def matrix_norm(matrix: sp.spmatrix) -> float:
    """``|A|_inf``, the largest absolute row sum (0 for an empty matrix)."""
    return float(abs(matrix).sum(axis=1).max()) if matrix.shape[0] else 0.0


def checked_solve(factorization: Factorization, matrix: sp.spmatrix, rhs: np.ndarray, what: str,
                  tol: float = RESIDUAL_TOL, norm: float | None = None) -> np.ndarray:
    """Solve and verify: finite entries and ``|A x - b| <= tol (|A|_inf |x| + |b|)`` (inf-norms).

    ``norm`` is ``|A|_inf`` (:func:`matrix_norm`) when the caller solves the same matrix many
    times: computing it costs more than a small system's solve.

    Raises
    ------
    SolverError
        naming ``what`` (e.g. "steady conduction") and the residual found.
    """
    try:
        x = factorization.solve(rhs)
    except SolverError as exc:
        raise SolverError(f"{what}: {exc}") from None
    if not np.all(np.isfinite(x)):
        raise SolverError(f"{what}: the solution is not finite (singular or ill-posed system)")
    a_norm = matrix_norm(matrix) if norm is None else norm
    scale = a_norm * float(np.abs(x).max(initial=0.0)) + float(np.abs(rhs).max(initial=0.0))
    residual = float(np.abs(matrix @ x - rhs).max(initial=0.0))
    if scale > 0 and residual > tol * scale:
        raise SolverError(f"{what}: linear solve residual {residual / scale:.2e} (relative) exceeds {tol:g}: "
                          "the system is singular or too ill-conditioned")
    return x


def null_modes(matrix: sp.spmatrix, modes: Mapping[str, np.ndarray], tol: float = 1e-9) -> list[str]:
    """Names of the ``modes`` (vectors on the matrix's unknowns) that the matrix annihilates.

    A mode ``r`` counts as free when ``|A r| <= tol |A|_inf |r|``: a rigid motion that no
    constraint touches, or a uniform temperature with no imposed temperature and no
    convection. Modes that vanish on the unknowns (fully constrained) are skipped.
    """
    a_norm = matrix_norm(matrix)
    free = []
    for name, r in modes.items():
        r_norm = float(np.abs(r).max(initial=0.0))
        if r_norm == 0.0:
            continue
        if float(np.abs(matrix @ r).max(initial=0.0)) <= tol * a_norm * r_norm:
            free.append(name)
    return free
