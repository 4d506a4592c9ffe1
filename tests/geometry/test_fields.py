"""FieldStore (core.fields) and the MaterialPoints store built on it."""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.core.fields import FieldStore
from lmesim.geometry.material_points import MaterialPoints


def test_add_get_contains_names():
    store = FieldStore(3)
    assert store.count == 3
    assert store.names() == [] and "T" not in store
    t = store.add("T", [300.0, 310.0, 320.0])
    np.testing.assert_array_equal(t, [300.0, 310.0, 320.0])
    store.add("stress", np.zeros((3, 2, 2)))
    assert "T" in store and "stress" in store and "other" not in store
    assert store.names() == ["T", "stress"]
    assert list(store) == ["T", "stress"]
    np.testing.assert_array_equal(store["T"], [300.0, 310.0, 320.0])
    assert store["stress"].shape == (3, 2, 2)
    # replacing keeps the name once
    store.add("T", np.ones(3))
    assert store.names() == ["T", "stress"]
    np.testing.assert_array_equal(store["T"], 1.0)


@pytest.mark.parametrize("values", [np.zeros(2), np.zeros((4, 3)), np.float64(1.0), []])
def test_wrong_row_count_raises(values):
    store = FieldStore(3)
    with pytest.raises(ValueError, match=r"field 'eps' has shape .* expected 3 rows"):
        store.add("eps", values)
    assert "eps" not in store


def test_missing_field_names_it():
    store = FieldStore(2)
    store.add("a", np.zeros(2))
    with pytest.raises(KeyError, match=r"no material-point field 'b' \(have \['a'\]\)"):
        store["b"]


def test_snapshot_is_a_copy():
    store = FieldStore(2)
    store.add("p", np.array([1.0, 2.0]))
    snap = store.snapshot()
    store["p"][:] = -1.0  # in-place change after the snapshot
    np.testing.assert_array_equal(snap["p"], [1.0, 2.0])
    store.restore(snap)
    np.testing.assert_array_equal(store["p"], [1.0, 2.0])
    # the restored field is a copy: changing the snapshot afterwards does not reach the store
    snap["p"][:] = 99.0
    np.testing.assert_array_equal(store["p"], [1.0, 2.0])
    # and a second restore from the same snapshot gives the snapshot's (changed) values
    store.restore(snap)
    np.testing.assert_array_equal(store["p"], [99.0, 99.0])


def test_restore_checks_rows():
    store = FieldStore(2)
    with pytest.raises(ValueError, match="expected 2 rows"):
        store.restore({"q": np.zeros(3)})


def test_material_points_fields():
    x = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.0]])
    mp = MaterialPoints(x, [0.1, 0.2, 0.3], [0.5, 0.5, 0.5], [0, 0, 1])
    assert mp.count == 3
    assert mp.names() == ["x", "weight", "h", "simplex"]
    np.testing.assert_array_equal(mp.x, x)
    np.testing.assert_array_equal(mp.weight, [0.1, 0.2, 0.3])
    assert mp.weight.dtype == np.float64 and mp.simplex.dtype == np.int64
    assert mp["h"] is mp.h
    mp.add("alpha", np.zeros((3, 4)))
    assert "alpha" in mp
    with pytest.raises(ValueError, match="weight"):
        MaterialPoints(x, [0.1, 0.2], [0.5, 0.5, 0.5], [0, 0, 1])
