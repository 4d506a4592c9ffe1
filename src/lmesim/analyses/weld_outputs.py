"""A weld's thermal-history and residual-stress outputs, for any ``thermomechanical`` run (docs/outputs.md).

What a welding engineer reads off a run beside the temperatures: the peak temperature every
material point reached and its t8/5 cooling time (the committed state of the
:class:`~lmesim.physics.thermal_history.ThermalHistory` term, present in coupled thermal
runs), the heat-affected zone's width, and the stress components at the last state (the
residual stresses once the part has cooled and been unloaded).

* frame point fields: ``peak_temperature_K``, ``time_of_peak_s``, ``t85_s`` (NaN where
  undefined; coupled thermal runs) and, axisymmetric, the Cauchy stress components
  ``stress_rr_Pa``, ``stress_zz_Pa``, ``stress_hoop_Pa``, ``stress_rz_Pa``;
* metrics (coupled thermal runs): ``max_peak_temperature_K``, ``max_t85_s``, ``min_t85_s``
  (over the points that have a t8/5; absent when none has: summary.json holds no NaN) and,
  axisymmetric, ``haz_width_mm:inner``, ``haz_width_mm:mid``, ``haz_width_mm:outer``
  (:func:`haz_width`);
* plots (2D): ``peak_temperature.png`` (the peak temperature on the deformed body with the
  HAZ outline at ``[output] haz_temperature_K``), ``t85_map.png`` (the points that have a
  t8/5), and, axisymmetric, ``residual_stress.png`` (radial, axial, hoop and von Mises stress
  at the last state, MPa, one colour scale per panel). Lengths in mm. A tube (an axisymmetric
  body off the axis) is drawn on its wall alone, not mirrored about the axis;
* a friction weld's process outputs (:mod:`lmesim.analyses.weld_process`): the history column
  ``upset_mm``, the metrics ``process_time_s``, ``upset_mm``, ``peak_temperature_K``,
  ``melting_temperature_K``, ``max_penetration_um``, ``flash_overhang_mm:inner|outer``, the fold
  warning, and the plots ``weld_history.png`` and ``weld_snapshots.png``.

Called from :mod:`lmesim.analyses.thermomechanical_outputs` (``history_columns``,
``history_row``, ``frame``, ``metrics``, ``plots``) with the analysis and its point values. SI
units but where a name says mm or MPa.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lmesim.analyses import weld_process
from lmesim.analyses.base import Step
from lmesim.analyses.common import nodal_average
from lmesim.core.outputs import PlotRequest
from lmesim.physics.thermal_history import ThermalHistory, t85_seconds

#: samples along each HAZ line (the width is interpolated between two of them)
HAZ_SAMPLES = 2001
#: the radii at which the HAZ width is reported: the body's inner, mid and outer reference radius
HAZ_LINES = ("inner", "mid", "outer")


def history_fields(analysis: Any, step: Step, pv: dict[str, np.ndarray]) -> dict[str, np.ndarray] | None:
    """Peak temperature (K), its time (s) and t8/5 (s, NaN where undefined) at the points, (m,) each;
    None when the run has no :class:`ThermalHistory` term (isothermal runs).

    The initial state (no step committed) shows its own temperature as the peak, at its time.
    """
    term = next((t for t in analysis.problem.terms if isinstance(t, ThermalHistory)), None)
    if term is None:
        return None
    st = step.state["state"]
    ts = (st.terms or {}).get(term.name) or term.initial_state()
    T = pv["T_K"]
    peak = np.maximum(ts["peak_temperature_K"], T)
    when = np.where(ts["peak_temperature_K"] >= T, ts["time_of_peak_s"], step.time_s)
    return {"peak_temperature_K": peak, "time_of_peak_s": when, "t85_s": t85_seconds(ts["t8_s"], ts["t5_s"])}


def history_columns(analysis: Any) -> list[str]:
    """The weld's history.csv columns: ``upset_mm`` for a frictional run (:mod:`lmesim.analyses.weld_process`)."""
    return weld_process.history_columns(analysis)


def history_values(analysis: Any, step: Step) -> list[float]:
    """The values of :func:`history_columns` at ``step`` (and the note of a folded outline, once)."""
    return weld_process.history_values(analysis, step)


def stress_components(sig: np.ndarray) -> dict[str, np.ndarray]:
    """The axisymmetric Cauchy stress components (m,) each, Pa, of ``sig`` (m, 3, 3) in the order r, z, theta."""
    return {"stress_rr_Pa": sig[:, 0, 0].copy(), "stress_zz_Pa": sig[:, 1, 1].copy(),
            "stress_hoop_Pa": sig[:, 2, 2].copy(), "stress_rz_Pa": sig[:, 0, 1].copy()}


def point_fields(analysis: Any, step: Step, pv: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The frame's extra point fields: the thermal history and, axisymmetric, the stress components."""
    out: dict[str, np.ndarray] = {}
    hist = history_fields(analysis, step, pv)
    if hist is not None:
        out.update(hist)
    if analysis.disc.kind == "axisymmetric":
        out.update(stress_components(pv["stress_Pa"]))
    return out


def line_values(nodes: np.ndarray, simplices: np.ndarray, values: np.ndarray, r: float,
                z: np.ndarray) -> np.ndarray:
    """A nodal field, linear on each simplex, at the points ``(r, z_k)`` of a line, (k,) (NaN outside the body).

    nodes : (n, 2) reference positions, m; simplices : (s, 3); values : (n,); r : the line's
    first coordinate, m; z : (k,) the second coordinates of the samples, m
    """
    tri = nodes[simplices]  # (s, 3, 2)
    tol = 1e-9 * max(float(np.ptp(nodes[:, 0])), 1e-300)
    near = np.flatnonzero((tri[:, :, 0].min(axis=1) <= r + tol) & (tri[:, :, 0].max(axis=1) >= r - tol))
    out = np.full(z.size, np.nan)
    if near.size == 0:
        return out
    a, b, c = tri[near, 0], tri[near, 1], tri[near, 2]  # (e, 2) each
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])  # (e,)
    pr = r - a[:, 0][None, :]  # (k, e)
    pz = z[:, None] - a[:, 1][None, :]
    l1 = (pr * (c[:, 1] - a[:, 1]) - pz * (c[:, 0] - a[:, 0])) / det
    l2 = (pz * (b[:, 0] - a[:, 0]) - pr * (b[:, 1] - a[:, 1])) / det
    l0 = 1.0 - l1 - l2
    inside = (l0 >= -1e-9) & (l1 >= -1e-9) & (l2 >= -1e-9)  # (k, e)
    hit = inside.any(axis=1)
    j = np.argmax(inside, axis=1)  # the first simplex holding each sample
    k = np.arange(z.size)
    v = values[simplices[near]]  # (e, 3)
    interp = l0[k, j] * v[j, 0] + l1[k, j] * v[j, 1] + l2[k, j] * v[j, 2]
    out[hit] = interp[hit]
    return out


def haz_width(nodes: np.ndarray, simplices: np.ndarray, peak_nodes: np.ndarray, r: float,
              haz_temperature_K: float) -> float:
    """Axial extent (m) from the bottom face (z_min) of the zone hotter than ``haz_temperature_K`` at radius r.

    The peak temperature (nodal values (n,), K, on the reference triangulation, linear on
    each simplex) is sampled at :data:`HAZ_SAMPLES` points from z_min to z_max along the line
    ``r = const``; the width is where it first falls to ``haz_temperature_K`` from below,
    interpolated linearly between two samples: 0 when the bottom is not above it, the body's
    whole length when the line never falls to it.
    """
    z0, z1 = float(nodes[:, 1].min()), float(nodes[:, 1].max())
    z = np.linspace(z0, z1, HAZ_SAMPLES)
    v = line_values(nodes, simplices, peak_nodes, r, z)
    ok = np.isfinite(v)
    z, v = z[ok], v[ok]
    if v.size == 0 or v[0] <= haz_temperature_K:
        return 0.0
    below = np.flatnonzero(v <= haz_temperature_K)
    if below.size == 0:
        return z1 - z0
    i = int(below[0])  # v[i - 1] > haz >= v[i]
    frac = (v[i - 1] - haz_temperature_K) / (v[i - 1] - v[i])
    return float(z[i - 1] + frac * (z[i] - z[i - 1]) - z0)


def haz_radii(nodes: np.ndarray) -> dict[str, float]:
    """The inner, mid and outer reference radius (m) of an axisymmetric body's nodes (n, 2)."""
    r_in, r_out = float(nodes[:, 0].min()), float(nodes[:, 0].max())
    return {"inner": r_in, "mid": 0.5 * (r_in + r_out), "outer": r_out}


def metrics(analysis: Any, last: Step, pv: dict[str, np.ndarray]) -> dict[str, float]:
    """The thermal-history metrics of the last step (none without a :class:`ThermalHistory` term)."""
    hist = history_fields(analysis, last, pv)
    out = weld_process.metrics(analysis, last, hist)
    if hist is None:
        return out
    out["max_peak_temperature_K"] = float(hist["peak_temperature_K"].max())
    _weld_warnings(analysis, out["max_peak_temperature_K"], float(pv["eq_plastic_strain"].max()))
    t85 = hist["t85_s"][np.isfinite(hist["t85_s"])]
    if t85.size:
        out.update(max_t85_s=float(t85.max()), min_t85_s=float(t85.min()))
    disc = analysis.disc
    haz = float(analysis.case["output"]["haz_temperature_K"])
    if disc.kind == "axisymmetric" and float(analysis.case["initial"]["temperature_K"]) >= haz:
        # a body that starts above the transformation temperature (hot forming) has no HAZ to measure
        if not any("no HAZ widths" in w for w in analysis.warnings):
            analysis.warnings.append(f"the body starts at or above [output] haz_temperature_K = {haz:g} K: no HAZ "
                                     "widths are reported (every point has passed it)")
    elif disc.kind == "axisymmetric":
        peak_nodes = nodal_average(disc, hist["peak_temperature_K"])
        u_z = analysis._nodal(last.state["state"])[0][:, 1]  # (n,) axial displacement at the nodes, m
        z0, z1 = float(disc.nodes[:, 1].min()), float(disc.nodes[:, 1].max())
        for name, r in haz_radii(disc.nodes).items():
            width = haz_width(disc.nodes, disc.simplices, peak_nodes, r, haz)
            out[f"haz_width_reference_mm:{name}"] = width * 1e3
            out[f"haz_width_mm:{name}"] = deformed_width(disc.nodes, disc.simplices, u_z, r, z0, z0 + width) * 1e3
            if width >= (z1 - z0) * (1 - 1e-9) and not any("reaches the end of the model" in w
                                                              for w in analysis.warnings):
                analysis.warnings.append(f"the HAZ (peak above {haz:g} K) reaches the end of the model (z = "
                                         f"{z1 * 1e3:.4g} mm) at the {name} radius: its width is a lower bound and "
                                         "the cut's thermal condition shapes the result; lengthen the model")
    return out


#: equivalent plastic strain beyond which the flash is warned about (the total-Lagrangian basis stretched)
DISTORTION_STRAIN = 3.0


def _weld_warnings(analysis: Any, peak_K: float, strain: float) -> None:
    """Warnings a welding engineer must see: an interface above the solidus, a flash strained past what the
    reference basis carries well (each said once)."""
    friction = weld_process.friction_terms(analysis.problem.terms)
    said = " ".join(analysis.warnings)
    for term in friction:
        if peak_K > term.solidus_K and "above its solidus" not in said:
            analysis.warnings.append(f"the weld's hottest point reached {peak_K:.0f} K, above its solidus "
                                     f"({term.solidus_K:g} K, contact {term.label!r}): the friction coefficient "
                                     "falls there and the interface is partly molten in this model's terms")
    if friction and strain > DISTORTION_STRAIN and "strained past" not in said:
        analysis.warnings.append(f"the flash is strained past {DISTORTION_STRAIN:g} (equivalent plastic strain "
                                 f"{strain:.2f}): the total-Lagrangian basis interpolates it less well there")


def deformed_width(nodes: np.ndarray, simplices: np.ndarray, u_z: np.ndarray, r: float, z_bottom: float,
                   z_top: float) -> float:
    """Axial distance (m) in the deformed part between the material points at reference (r, z_bottom) and
    (r, z_top): ``(z_top + u_z(top)) - (z_bottom + u_z(bottom))``, u_z (n,) the nodal axial displacement,
    linear on the reference simplices (what an etched section of the finished weld shows)."""
    u = line_values(nodes, simplices, u_z, r, np.array([z_bottom, z_top]))
    if not np.all(np.isfinite(u)):
        return float(z_top - z_bottom)
    return float((z_top + u[1]) - (z_bottom + u[0]))


def _mm_axes(analysis: Any) -> tuple[str, str]:
    return ("r [mm]", "z [mm]") if analysis.disc.kind == "axisymmetric" else ("x [mm]", "y [mm]")


def plots(analysis: Any, last: Step, pv: dict[str, np.ndarray], history: np.ndarray | None = None
          ) -> list[PlotRequest]:
    """``peak_temperature.png``, ``t85_map.png`` and ``residual_stress.png`` of a 2D run (see the module), and
    a frictional run's ``weld_history.png`` (from ``history``, (rows, columns) with ``time_s`` first) and
    ``weld_snapshots.png`` (:func:`lmesim.analyses.weld_process.plots`).

    A tube (an axisymmetric body off the axis) is drawn on its wall alone, not mirrored about the axis.
    """
    disc = analysis.disc
    if disc.dim != 2:
        return []
    name = analysis.case.name
    st = last.state["state"]
    u_nodes, _ = analysis._nodal(st)
    u_pts = analysis.bb.sf.interpolate(analysis.body.split(st.z)[0])
    points_mm = (disc.points.x + u_pts) * 1e3
    axisym = disc.kind == "axisymmetric"
    mirror = weld_process.mirrored(analysis)
    when = f"t = {last.time_s:.4g} s"
    out: list[PlotRequest] = []
    hist = history_fields(analysis, last, pv)
    if hist is not None:
        haz = float(analysis.case["output"]["haz_temperature_K"])
        out.append(PlotRequest("peak_temperature.png", "field", {
            "nodes": disc.nodes * 1e3, "simplices": disc.simplices,
            "values": nodal_average(disc, hist["peak_temperature_K"]), "label": "peak temperature [K]",
            "title": f"{name}: peak temperature up to {when} (deformed), HAZ above {haz:g} K",
            "displaced": (disc.nodes + u_nodes) * 1e3, "axis_names": _mm_axes(analysis), "mirror": mirror,
            "levels": [haz], "level_label": f"HAZ: peak {haz:g} K"}))
        if np.isfinite(hist["t85_s"]).any():
            out.append(PlotRequest("t85_map.png", "points", {
                "points": points_mm, "values": hist["t85_s"], "label": "t8/5 [s]", "axis_names": _mm_axes(analysis),
                "title": f"{name}: t8/5 (800-500 degC) at {when}; grey: none", "mirror": mirror}))
    if axisym:
        sig = pv["stress_Pa"] / 1e6
        panels = [("radial", sig[:, 0, 0], True), ("axial", sig[:, 1, 1], True), ("hoop", sig[:, 2, 2], True),
                  ("von Mises", pv["von_mises_Pa"] / 1e6, False)]
        out.append(PlotRequest("residual_stress.png", "panels", {
            "points": points_mm, "panels": panels, "label": "MPa", "axis_names": _mm_axes(analysis),
            "title": f"{name}: Cauchy stress at {when} (deformed)"}))
    return out + weld_process.plots(analysis, last, history)
