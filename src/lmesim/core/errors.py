"""One error hierarchy for the whole package.

Two families, because the application treats them differently:

* :class:`InputError`: the user's input is wrong (a case file key, a mesh, a node set
  the basis cannot be built on). The CLI prints one line naming the file and key and
  exits with code 2; nothing that looks like a result is written.
* :class:`SolverError`: the input was accepted but the computation failed (a singular
  system, a residual that does not vanish, a Newton iteration that does not converge).
  The runner keeps what was computed, marks ``summary.json`` ``"failed"`` with a message
  that says where and when, and the CLI exits with code 1.

Every module raises a subclass of one of them, so callers can catch the family.
"""

from __future__ import annotations


class LmesimError(Exception):
    """Base class of every error lmesim raises on purpose."""


class InputError(LmesimError, ValueError):
    """Bad input; the message is one line naming the file, key or item."""


class CaseError(InputError):
    """Invalid case file; the message is one line naming the file and the key."""


class SolverError(LmesimError, RuntimeError):
    """A computation on accepted input failed; the message says where and when."""


class RunInterrupted(LmesimError):
    """The run was stopped by SIGINT or SIGTERM; what was computed is kept."""
