"""Newton on the coupled step: quadratic convergence with the exact tangent, step cuts, failure at dt_min.

* An axisymmetric P265GH (Table 4.3) bar pulled quasi-statically into plasticity: in the
  convergence basin (scaled residual r_k <= 0.05) the observed order
  ``log(r_k+1 / r_k) / log(r_k / r_k-1)`` on iterates above round-off (r > 1e-10) is >= 1.8;
  with a deliberately wrong tangent (the u-u block scaled by 1.3, or the u-T coupling
  block dropped) it is linear, so that the test can fail.
* A step Newton cannot converge in ``max_iterations`` is cut and retried from the same
  state (the material points untouched), and counted in history.csv's ``step_cuts``.
* A run whose step still fails at dt_min stops with a SolverError that names the time,
  the step and the worst residual's node; the run directory keeps history.csv with the
  steps done.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from lmesim.app.runner import prepare, run_case
from lmesim.io.case import load_case
from lmesim.physics.thermomechanics import CoupledBody
from lmesim.solvers.newton import NewtonFailure

PULL = """
[case]
name = "pull"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.005
length_m = 0.02
divisions = [2, 4]
perturbation = 0.2
points_per_simplex = 1

[basis]
volumetric = "{volumetric}"

[material]
preset = "P265GH_table_4_3"

[time]
end_s = {end}
dt_s = 1.0
{time}

[solver]
newton_tol = 1e-10
reuse_tangent = {reuse}
max_iterations = {iterations}

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[bc]]
type = "displacement"
region = "z_max"
z_m = {{times_s = [0.0, 1.0, 5.0], values = [0.0, {first}, 0.002]}}
"""

BASIN, ROUND_OFF = 0.05, 1e-10


def _case(tmp_path, end=2.0, iterations=40, time="", first=1e-4, name="pull.toml", volumetric="nodal_patch",
          reuse="false"):
    """The pull; Newton's own convergence is tested with a new tangent every iteration (reuse false)."""
    path = tmp_path / name
    path.write_text(PULL.format(end=end, iterations=iterations, time=time, first=first, volumetric=volumetric,
                                reuse=reuse))
    return path


def _orders(history) -> list[float]:
    """Observed orders of the triplets in the basin, above round-off, of one step's combined residuals."""
    r = np.max(np.asarray(history), axis=1)  # Newton stops on max(mechanical, thermal)
    out = []
    for k in range(1, r.size - 1):
        if r[k - 1] <= BASIN and r[k + 1] > ROUND_OFF:
            out.append(float(np.log(r[k + 1] / r[k]) / np.log(r[k] / r[k - 1])))
    return out


def _steps(tmp_path, n_steps: int, volumetric: str = "pointwise"):
    a = prepare(load_case(_case(tmp_path, volumetric=volumetric)))
    out = []
    for s in a.steps():
        if s.state["report"] is not None:
            out.append((s, a.point_values(s)["eq_plastic_strain"].max()))
        if len(out) == n_steps:
            break
    return a, out


def test_newton_converges_quadratically_on_plastic_steps(tmp_path):
    """Newton's rate in its basin, on the thesis's pointwise form (the tangent of either form is exact:
    tests/physics/test_volumetric.py; on this 15-node body the nodal-patch form's pre-asymptotic,
    line-searched phase is longer, so its rate is checked at the end of each step below)."""
    _, steps = _steps(tmp_path, 2)
    orders = []
    for s, p_max in steps:
        report = s.state["report"]
        assert p_max > 1e-3  # plastic (P265GH yields at a strain of ~1e-3)
        assert report.converged and max(report.history[-1]) <= 1e-10
        orders += _orders(report.history)
    # measured: 1.96 and 2.16 (steps 1 and 2; step 1 enters plasticity from the elastic predictor)
    assert len(orders) >= 2
    assert min(orders) >= 1.8, orders


def test_newton_ends_quadratically_on_plastic_steps_of_the_nodal_patch_form(tmp_path):
    """The last triplet of each plastic step whose residuals are all above 1e-11 (the scaled residual's
    round-off here is 1e-12: a quadratic step from 2.5e-8 would reach 2e-15, it stops at 8e-13 to
    1.2e-12): order >= 1.8 (measured 2.0 and 2.0; the steps take 8 and 12 iterations against 7 and 9
    pointwise: the line search works longer while points yield)."""
    _, steps = _steps(tmp_path, 2, "nodal_patch")
    for s, p_max in steps:
        report = s.state["report"]
        assert p_max > 1e-3 and report.converged
        r = np.max(np.asarray(report.history), axis=1)
        k = int(np.flatnonzero(r > 1e-11)[-1])
        order = float(np.log(r[k] / r[k - 1]) / np.log(r[k - 1] / r[k - 2]))
        assert order >= 1.8, (order, r)


def _wrong(mode: str):
    original = CoupledBody.tangent_data

    def tangent_data(self, terms):
        data = original(self, terms)
        res, w, sf, pat, bb = terms.update, self.weight, self.bb.sf, self.pattern, self.bb
        if mode == "uu":
            uu = np.ascontiguousarray(w[:, None, None, None, None] * res.A)
            return data + 0.3 * pat.vector_data(sf, sf.grads, sf.grads, bb.hoop, bb.hoop, uu, "u")
        ut = np.ascontiguousarray((w[:, None, None] * res.dPdT)[..., None])
        return data - pat.mixed_data(sf, sf.grads, bb.hoop, self._values_op, ut, "u", "T")

    return tangent_data


@pytest.mark.parametrize("mode", ["uu", "no_mixed"])
def test_a_wrong_tangent_converges_linearly(tmp_path, monkeypatch, mode):
    monkeypatch.setattr(CoupledBody, "tangent_data", _wrong(mode))
    _, steps = _steps(tmp_path, 1)
    report = steps[0][0].state["report"]
    r = np.max(np.asarray(report.history), axis=1)
    keep = (r[:-1] <= BASIN) & (r[1:] > ROUND_OFF)
    # the order as the slope of log r_k+1 against log r_k over the basin: single triplets of the
    # no_mixed tangent alternate (0.1, 7), their pairs contract at a constant rate.
    # Measured: uu 1.00 in 19 iterations (contraction 0.23 per iteration), no_mixed 0.96 in 17
    slope = np.polyfit(np.log(r[:-1][keep]), np.log(r[1:][keep]), 1)[0]
    assert keep.sum() >= 4 and slope < 1.5, (slope, r)
    assert report.iterations > 12  # against 10 with the exact tangent (same step, residual 2.3 at the start)


def test_a_failed_step_is_cut_and_not_committed(tmp_path):
    """max_iterations = 3 on the step into plasticity: cut (and counted), the material state untouched."""
    a = prepare(load_case(_case(tmp_path, end=1.0, iterations=3, time="dt_min_s = 0.001", first=4e-4)))
    steps = a.steps()
    first = next(steps)
    state = first.state["state"]
    before = {k: np.array(state.store[k]) for k in ("p", "Fp", "F_prev", "T_prev")}
    with pytest.raises(NewtonFailure):
        a.problem.step(state, 1.0)  # the full step cannot converge in 3 iterations
    for k, v in before.items():
        np.testing.assert_array_equal(state.store[k], v)  # a rejected step never touches the points
    accepted = list(steps)
    assert accepted[0].state["cuts"] > 0
    assert accepted[0].time_s == pytest.approx(1.0 * 0.5 ** accepted[0].state["cuts"])
    assert all(s.state["report"].iterations <= 3 for s in accepted)
    assert accepted[-1].time_s == pytest.approx(1.0)
    times = [s.time_s for s in accepted]
    assert np.all(np.diff(times) > 0)


def test_a_run_failing_at_dt_min_stops_with_the_place_and_keeps_its_history(tmp_path):
    """Step 1 is elastic and easy; step 2 jumps to a strain of 0.1 and cannot converge in 2 iterations."""
    out = tmp_path / "run"
    case = _case(tmp_path, end=2.0, iterations=2, time="dt_min_s = 0.25", first=1e-6)
    summary = run_case(case, out, progress=False)
    assert summary["status"] == "failed"
    msg = summary["message"]
    for words in ("step 2", "t = 1 s", "smallest step", "worst residual", "of node", "X = ("):
        assert words in msg, msg
    with open(out / "history.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(float(r["step"])) for r in rows] == [0, 1]  # the steps done, nothing of the failed one
    assert (out / "summary.json").is_file()
