"""lmesim: meshfree Local Maximum Entropy thermo-mechanics.

SI units everywhere: metres, seconds, kelvin, pascals, watts, kilograms.

``lmesim.run_case``, ``lmesim.check_case`` and ``lmesim.sweep`` are the API behind
``lmesim run``, ``lmesim check`` and ``lmesim sweep``; they are imported on first use, so ``import lmesim.basis`` loads
neither the application layer nor matplotlib, meshio or tqdm. Bad input raises an
:class:`InputError` (a :class:`CaseError` for the case file); a failed solve returns
a summary with ``status = "failed"``.
"""

import os
from typing import Any

__version__ = "0.2.0"

# Idle OpenMP threads sleep instead of spinning (libgomp runs numba's parallel kernels,
# Intel's runtime runs MKL PARDISO): spinning numba workers took the cores from PARDISO
# (0.50 s against 0.33 s per factorisation of 9,900 coupled unknowns on 2 cores), and the
# kernels themselves lose nothing measurable. Set before the first parallel region starts
# the thread pools; an explicit setting in the environment wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("KMP_BLOCKTIME", "0")

from lmesim.core.errors import CaseError, InputError, LmesimError, SolverError

__all__ = ["CaseError", "InputError", "LmesimError", "SolverError", "__version__", "check_case", "run_case",
           "sweep"]


def __getattr__(name: str) -> Any:
    if name in ("run_case", "check_case"):
        from lmesim.app import runner

        return getattr(runner, name)
    if name == "sweep":  # lmesim.sweep(SWEEP.toml, out=DIR): the records of lmesim sweep (docs/sweeps.md)
        from lmesim.app.sweep import run_sweep

        return run_sweep
    raise AttributeError(f"module 'lmesim' has no attribute {name!r}")
