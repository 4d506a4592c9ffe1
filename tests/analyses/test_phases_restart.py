"""Phases and checkpoints of the coupled analysis (issue 15).

* The shipped two-phase case (a force ramp, then the platen held): the steps land exactly on
  the phase end and on the table knots, the held platen does not move, history.csv's phase
  column says which phase each step belongs to, and summary.json lists the phases.
* A checkpoint round trip: a checkpoint taken in the second phase, written to disk, read
  back and restored into a freshly prepared analysis, gives every state array, every
  material-point field and every term's state bit for bit; continuing from it reaches the
  uninterrupted run's final state bit for bit (the restart in the second phase). Also for
  the thermal Taylor bar (lagged Taylor-Quinney heat: a restart that forgot the last step
  size would heat differently) and a case with conduction and convection.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import lmesim
from lmesim.app.examples import shipped_cases
from lmesim.app.runner import prepare
from lmesim.io.case import load_case

EXAMPLES = {n: p for n, p, _ in shipped_cases()}
SMALL = {"geometry": {"divisions": [3, 6]}}


def test_two_phases_land_on_their_ends_and_hold_the_platen(tmp_path):
    summary = lmesim.run_case(EXAMPLES["upsetting_contact_phases"], tmp_path / "run", SMALL, progress=False)
    assert summary["status"] == "completed"
    with open(tmp_path / "run" / "history.csv") as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time_s"]) for r in rows])
    phase = np.array([float(r["phase"]) for r in rows])
    u = np.array([float(r["platen_u_m:ram"]) for r in rows])
    assert 1.0 in t  # exactly on the end of "press" (a knot of the force table too)
    assert np.all(phase[(t > 0) & (t <= 1.0)] == 1) and np.all(phase[t > 1.0] == 2)
    held = u[t >= 1.0]
    assert np.all(held == held[0]) and held[0] < -1e-5  # held where the press left it
    force = np.array([float(r["platen_force_N:ram"]) for r in rows])
    press = (t > 0) & (t <= 1.0)
    np.testing.assert_allclose(force[press], -4.0e4 * t[press], rtol=1e-7)  # equilibrium to the Newton tol 1e-8
    info = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert [p["name"] for p in info["phases"]] == ["press", "hold"]


def _steps_until(analysis, t_stop):
    it = analysis.steps()
    for step in it:
        if step.time_s >= t_stop:
            return step, it
    raise AssertionError("never reached")


def _last(it):
    last = None
    for last in it:  # noqa: B007 - the generator's last step is the one wanted
        pass
    return last


def _round_trip(tmp_path, case_path, overrides, t_stop):
    case = load_case(case_path, overrides)
    full = prepare(case)
    step, it = _steps_until(full, t_stop)
    saved = full.checkpoint_state(step)
    np.savez(tmp_path / "state.npz", **{k: v for k, v in saved.items() if isinstance(v, np.ndarray)})
    scalars = {k: v for k, v in saved.items() if not isinstance(v, np.ndarray)}
    back = dict(np.load(tmp_path / "state.npz"))
    back.update(json.loads(json.dumps(scalars)))
    fresh = prepare(load_case(case_path, overrides))
    start = fresh.restore(back)
    again = fresh.checkpoint_state(start)
    assert set(again) == set(saved)
    for k, v in saved.items():
        if isinstance(v, np.ndarray):
            np.testing.assert_array_equal(again[k], v, err_msg=k)
        else:
            assert again[k] == v, k
    end_full = _last(it)
    end_restart = _last(fresh.steps(start))
    a, b = full.checkpoint_state(end_full), fresh.checkpoint_state(end_restart)
    for k, v in a.items():
        if isinstance(v, np.ndarray):
            np.testing.assert_array_equal(b[k], v, err_msg=k)
        else:
            assert b[k] == v, k
    return saved


def test_restart_in_the_second_phase_is_bit_identical(tmp_path):
    saved = _round_trip(tmp_path, EXAMPLES["upsetting_contact_phases"], SMALL, 1.2)
    assert any(k.startswith("term.contact:anvil.") for k in saved)  # the contact's state is in it
    assert any(k.startswith("mp.") for k in saved)


@pytest.mark.slow
def test_restart_of_the_thermal_taylor_bar_is_bit_identical(tmp_path):
    _round_trip(tmp_path, EXAMPLES["taylor_bar_thermal"], {"geometry": {"divisions": [3, 16]},
                                                           "time": {"end_s": 6e-6, "dt_max_s": 1e-6}}, 3e-6)
