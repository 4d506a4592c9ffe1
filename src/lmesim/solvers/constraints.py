"""Linear constraints ``u = T q + g`` on the dofs of a discrete system.

Two kinds, enough for every analysis so far and for the rigid platen of the coupled
solver:

* **fixed dofs** (Dirichlet values on nodal coefficients), each with a value that may
  depend on time: the dof has no column in ``T`` and its value sits in ``g``;
* **tied groups**: a set of dofs that share one master unknown (the axial dof of the
  nodes under a rigid platen), driven either by a force ``F(t)`` (the master is free
  and receives ``F``) or by a displacement ``u(t)`` (the master is prescribed).

The reduced system is ``T^T A T q = T^T (b - A g) + f_master``; reactions are
``A u - b`` on the fixed dofs and its sum over each tied group. SI units.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: value of a constrained dof at time t (s): a callable f(t) -> (k,) or a number
DofValue = Callable[[float], np.ndarray]


@dataclass
class TiedGroup:
    """Dofs sharing one master unknown; ``force`` (N) or ``displacement`` (m) drives it."""

    name: str
    dofs: np.ndarray  # (k,) dof indices
    force: Callable[[float], float] | None = None
    displacement: Callable[[float], float] | None = None


class Constraints:
    """Fixed dofs and tied groups of an ``n_dofs`` system; build with :meth:`fix` and :meth:`tie`.

    Later :meth:`fix` calls win on dofs given twice (as the conditions of a case file
    are applied in order). A dof may not be both fixed and tied.
    """

    def __init__(self, n_dofs: int):
        self.n_dofs = int(n_dofs)
        self._fixed: list[tuple[np.ndarray, DofValue]] = []
        self.groups: list[TiedGroup] = []
        self._t: sp.csr_matrix | None = None

    def fix(self, dofs: np.ndarray, value: DofValue) -> None:
        """Prescribe ``dofs`` (indices or a boolean mask) to ``value(t)`` (k,) or a scalar."""
        dofs = np.asarray(dofs)
        idx = np.flatnonzero(dofs) if dofs.dtype == bool else dofs.astype(np.int64)
        self._fixed.append((idx, value))
        self._t = None

    def tie(self, group: TiedGroup) -> None:
        """Add a tied group (exactly one of ``force`` and ``displacement`` must be given)."""
        if (group.force is None) == (group.displacement is None):
            raise ValueError(f"tied group {group.name!r} needs exactly one of force and displacement")
        self.groups.append(group)
        self._t = None

    @property
    def fixed(self) -> np.ndarray:
        """(N,) boolean mask of the fixed dofs (tied groups not included)."""
        mask = np.zeros(self.n_dofs, dtype=bool)
        for idx, _ in self._fixed:
            mask[idx] = True
        return mask

    def prescribed(self) -> np.ndarray:
        """(N,) mask of every dof whose value is given: fixed dofs and displacement-driven groups."""
        mask = self.fixed
        for g in self.groups:
            if g.displacement is not None:
                mask[g.dofs] = True
        return mask

    def holds(self, mode: np.ndarray) -> bool:
        """Whether the constraints stop the motion ``mode`` (N,): a prescribed dof moves in it, or a
        tied group's dofs would have to move apart (a group moves as one)."""
        scale = float(np.abs(mode).max(initial=0.0))
        if scale == 0.0 or float(np.abs(mode[self.prescribed()]).max(initial=0.0)) > 1e-12 * scale:
            return True
        return any(np.ptp(mode[g.dofs]) > 1e-12 * scale for g in self.groups)

    def matrix(self) -> sp.csr_matrix:
        """``T`` (N, nq): identity on free dofs, one column of ones per force-driven group."""
        if self._t is not None:
            return self._t
        fixed = self.fixed
        tied = np.zeros(self.n_dofs, dtype=bool)
        for g in self.groups:
            if np.any(fixed[g.dofs]) or np.any(tied[g.dofs]):
                raise ValueError(f"tied group {g.name!r} shares dofs with a fixed dof or another group")
            tied[g.dofs] = True
        free = np.flatnonzero(~fixed & ~tied)
        rows = [free]
        cols = [np.arange(free.size)]
        nq = free.size
        self._group_column = {}
        for g in self.groups:
            if g.force is not None:
                rows.append(np.asarray(g.dofs, dtype=np.int64))
                cols.append(np.full(len(g.dofs), nq))
                self._group_column[g.name] = nq
                nq += 1
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        self._t = sp.csr_matrix((np.ones(r.size), (r, c)), shape=(self.n_dofs, nq))
        return self._t

    @property
    def time_independent(self) -> bool:
        """Whether :meth:`offset` and :meth:`master_loads` are the same at every time: every fixed
        value is a number or an array (not a callable) and there is no tied group."""
        return not self.groups and not any(callable(value) for _, value in self._fixed)

    def offset(self, t: float) -> np.ndarray:
        """``g`` (N,): prescribed values at time t (s) on fixed dofs and displacement-driven groups."""
        g = np.zeros(self.n_dofs)
        for idx, value in self._fixed:
            g[idx] = value(t) if callable(value) else value
        for grp in self.groups:
            if grp.displacement is not None:
                g[grp.dofs] = grp.displacement(t)
        return g

    def master_loads(self, t: float) -> np.ndarray:
        """(nq,) loads on the master unknowns (the group forces), zero elsewhere."""
        out = np.zeros(self.matrix().shape[1])
        for grp in self.groups:
            if grp.force is not None:
                out[self._group_column[grp.name]] = grp.force(t)
        return out

    def group_reactions(self, residual: np.ndarray) -> dict[str, float]:
        """Total reaction (N) of each tied group from the full residual ``A u - b`` (N,)."""
        return {g.name: float(residual[g.dofs].sum()) for g in self.groups}
