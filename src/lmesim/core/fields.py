"""Field containers: named numpy arrays sharing their first axis (struct of arrays).

Every per-point quantity (position, integration weight, characteristic length, the
internal variables of the constitutive update) is one named array whose first axis
runs over the points. Adding a field never changes the layout of the others, so
solvers attach their state without a new type per analysis.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np


class FieldStore:
    """Struct-of-arrays store: named numpy arrays sharing their first axis.

    Parameters
    ----------
    count : number of rows (material points)
    """

    def __init__(self, count: int):
        self._fields: dict[str, np.ndarray] = {}
        self._count = int(count)

    @property
    def count(self) -> int:
        """Number of rows (material points)."""
        return self._count

    def add(self, name: str, values: np.ndarray) -> np.ndarray:
        """Attach (or replace) the field ``name``; its first axis must be ``count``."""
        values = np.asarray(values)
        if values.ndim == 0 or values.shape[0] != self.count:
            raise ValueError(
                f"field {name!r} has shape {values.shape}, expected {self.count} rows (material points)"
            )
        self._fields[name] = values
        return values

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._fields[name]
        except KeyError:
            raise KeyError(f"no material-point field {name!r} (have {sorted(self._fields)})") from None

    def __contains__(self, name: str) -> bool:
        return name in self._fields

    def __iter__(self) -> Iterator[str]:
        return iter(self._fields)

    def names(self) -> list[str]:
        """Names of the fields attached so far."""
        return list(self._fields)

    def snapshot(self) -> dict[str, np.ndarray]:
        """Copies of every field (for checkpoints and rejected steps)."""
        return {k: v.copy() for k, v in self._fields.items()}

    def restore(self, fields: dict[str, np.ndarray]) -> None:
        """Put back fields taken by :meth:`snapshot`."""
        for name, values in fields.items():
            self.add(name, np.array(values, copy=True))
