"""Property tests: for any admissible (F, T) the update obeys the second law and keeps det F^p = 1."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lmesim.core.fields import FieldStore
from lmesim.materials import ConstitutiveUpdate

from .conftest import model_materials

MATERIALS = model_materials()
UPDATES = {name: ConstitutiveUpdate(mat) for name, mat in MATERIALS.items()}

strain = st.lists(st.floats(-0.08, 0.08, allow_nan=False), min_size=9, max_size=9)


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(sorted(MATERIALS)), grad=strain, prev=strain,
       T_prev=st.floats(300.0, 1400.0), dT=st.floats(-20.0, 20.0), p_prev=st.floats(0.0, 1.0),
       dt=st.sampled_from([1e-5, 1e-3, 1e-1]))
def test_dissipation_is_non_negative_and_plastic_flow_is_isochoric(name, grad, prev, T_prev, dT, p_prev, dt):
    update = UPDATES[name]
    store = FieldStore(1)
    update.init_state(store, T_prev)
    G = np.array(prev).reshape(3, 3)
    G = 0.5 * (G + G.T)
    w, v = np.linalg.eigh(G - np.trace(G) / 3 * np.eye(3))
    store["Fp"][0] = v @ np.diag(np.exp(w)) @ v.T
    store["p"][0] = p_prev
    F = np.eye(3) + np.array(grad).reshape(1, 3, 3)
    res = update.evaluate(store, F, np.array([T_prev + dT]), dt)
    assert res.status[0] == 0
    assert res.dp[0] >= 0.0
    assert res.step_dissipation[0] >= 0.0  # second law: the incremental dissipation is >= 0
    assert abs(np.linalg.det(res.Fp[0]) - 1.0) < 1e-12
    # the F-F block of the reduced potential is symmetric for every state
    A = res.A[0].reshape(9, 9)
    assert np.abs(A - A.T).max() <= 1e-12 * np.abs(A).max()
    # no NaN or overflow anywhere in the admissible range
    assert np.isfinite(res.value[0]) and np.all(np.isfinite(res.P[0]))
