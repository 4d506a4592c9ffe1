"""Material points: one struct-of-arrays container with named fields.

Every per-point quantity (position, integration weight, characteristic length,
and later the internal variables of the constitutive update) is one named numpy
array whose first axis runs over the material points. Adding a field never
changes the layout of the others, so later solvers attach their state here.
"""

from __future__ import annotations

import numpy as np

from lmesim.core.fields import FieldStore

__all__ = ["FieldStore", "MaterialPoints"]


class MaterialPoints(FieldStore):
    """Struct-of-arrays store of material-point data.

    Parameters
    ----------
    x : (m, d) reference positions, metres
    weight : (m,) integration weights, m^3 (plane strain: per metre of depth;
        axisymmetric: per full turn, ``2 pi r dA``; 1D: per m^2 of section)
    h : (m,) characteristic length of the host simplex, metres (section 4.3)
    simplex : (m,) index of the host simplex
    """

    def __init__(self, x: np.ndarray, weight: np.ndarray, h: np.ndarray, simplex: np.ndarray):
        super().__init__(np.asarray(x).shape[0])
        self.add("x", np.asarray(x, dtype=float))
        self.add("weight", np.asarray(weight, dtype=float))
        self.add("h", np.asarray(h, dtype=float))
        self.add("simplex", np.asarray(simplex, dtype=np.int64))

    @property
    def x(self) -> np.ndarray:
        return self._fields["x"]

    @property
    def weight(self) -> np.ndarray:
        return self._fields["weight"]

    @property
    def h(self) -> np.ndarray:
        return self._fields["h"]

    @property
    def simplex(self) -> np.ndarray:
        return self._fields["simplex"]
