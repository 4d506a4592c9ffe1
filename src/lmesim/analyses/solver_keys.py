"""The ``[solver]`` keys that choose the linear solver, shared by every analysis that solves.

An analysis declares ``"solver": SOLVER`` in its sections (or merges
:data:`LINEAR_SOLVER_KEYS` into a ``[solver]`` section of its own, e.g. with Newton
tolerances) and builds its solvers with :func:`solver_options`. ``"auto"`` picks the direct
solver (PARDISO, or SuperLU where MKL is missing)
below :data:`~lmesim.solvers.linear.AUTO_AMG_MIN_UNKNOWNS` unknowns and AMG-preconditioned
CG above, for symmetric positive definite systems; an analysis whose matrix is indefinite
(a coupled u-T tangent) passes ``definite=False`` to
:func:`~lmesim.solvers.linear.make_solver` and gets the direct solver from ``"auto"``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lmesim.core.schema import Key, in_range, one_of
from lmesim.solvers.linear import (
    AMG_TOL,
    AUTO_AMG_MIN_UNKNOWNS,
    AUTO_AMG_MIN_UNKNOWNS_REUSED,
    LINEAR_SOLVERS,
    PARDISO_MIN_UNKNOWNS,
    pardiso_available,
)

#: Tightest and loosest accepted ``amg_tol``: below 1e-14 round-off stops the iteration short
#: of it; above 1e-8 the solution can fail the residual check of every solve.
AMG_TOL_RANGE = (1e-14, 1e-8)



def linear_solver_choice(*choices: str) -> Callable[[Any], str | None]:
    """One of ``choices``; "pardiso" only where MKL PARDISO can be loaded (so ``check`` refuses it)."""
    named = one_of(*choices)

    def check(v: Any) -> str | None:
        if (message := named(v)) is not None:
            return message
        if v == "pardiso" and not pardiso_available():
            return "needs MKL PARDISO, which is not installed here (pip install pypardiso; x86-64 only)"
        return None
    return check


#: what "direct" means, for the key descriptions
DIRECT_DOC = (f"direct (MKL PARDISO from {PARDISO_MIN_UNKNOWNS:,} unknowns where installed, else SuperLU; "
              "SuperLU for a matrix solved every step) | superlu | pardiso")

LINEAR_SOLVER_KEYS: dict[str, Key] = {
    "linear_solver": Key(str, "auto", f"auto (direct below {AUTO_AMG_MIN_UNKNOWNS:,} unknowns, "
                         f"{AUTO_AMG_MIN_UNKNOWNS_REUSED:,} for a transient's step matrix, or for an indefinite "
                         f"matrix; AMG above) | {DIRECT_DOC} | amg (pyamg smoothed aggregation preconditioning "
                         "CG; BiCGStab/GMRES with the non-symmetric test-side correction)",
                         linear_solver_choice(*LINEAR_SOLVERS)),
    "amg_tol": Key(float, AMG_TOL, "relative residual |A x - b| / |b| (2-norm) at which the AMG iteration stops, "
                   f"in [{AMG_TOL_RANGE[0]:g}, {AMG_TOL_RANGE[1]:g}] (used when AMG is chosen)",
                   in_range(*AMG_TOL_RANGE, closed=True)),
}

#: The ``[solver]`` section of an analysis that has no other solver keys.
SOLVER = LINEAR_SOLVER_KEYS


def solver_options(section: dict[str, Any]) -> dict[str, Any]:
    """``{"linear_solver": ..., "amg_tol": ...}`` from a validated ``[solver]`` section, as problem keywords."""
    return {"linear_solver": section.get("linear_solver", "auto"), "amg_tol": section.get("amg_tol", AMG_TOL)}
