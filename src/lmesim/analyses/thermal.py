"""Linear heat conduction: ``thermal_steady`` and ``thermal_transient`` (backward Euler).

Outputs (docs/outputs.md): history columns ``T_K:<probe>`` (and ``T_exact_K:<probe>``
with a ``slab_step`` reference, section 4.4), ``T_max_K``, ``T_min_K`` over the material
points; fields ``T_K`` at nodes and points, ``heat_flux_W_m2`` at points; metrics
``final_T_max_K``, ``final_T_min_K`` and, with a reference, ``max_probe_error_K`` and
``max_probe_error_percent_of_rise``; plots ``temperature_history.png`` and
``temperature_final.png``. SI units, temperatures in K.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np

from lmesim.analyses.base import CheckpointValue, Step, register
from lmesim.analyses.checkpointkeys import CHECKPOINT
from lmesim.analyses.common import BASIS, GEOMETRY, PROBE, REGION, MeshAnalysis
from lmesim.analyses.material_keys import ALWAYS, fill_from_preset, require
from lmesim.analyses.solver_keys import SOLVER, solver_options
from lmesim.analyses.timekeys import MAX_STEPS, check_time
from lmesim.core.case import time_value
from lmesim.core.errors import InputError, SolverError
from lmesim.core.outputs import FieldFrame, PlotRequest
from lmesim.core.schema import REQUIRED, Key, at_least, non_negative, one_of, positive
from lmesim.physics.analytic import SlabStepSeries
from lmesim.physics.conditions import BoundaryFlux, Convection, NodalValue
from lmesim.solvers.stepping import time_grid
from lmesim.solvers.thermal import ThermalProblem

_VALUE = (float, dict)
THERMAL_BCS = {
    "temperature": {"region": REGION,
                    "value_K": Key(_VALUE, REQUIRED, "temperature, K (number or {times_s, values})", positive)},
    "heat_flux": {"region": REGION,
                  "value_W_m2": Key(_VALUE, REQUIRED, "heat flux into the body, W/m^2 (number or table)")},
    "convection": {"region": REGION,
                   "h_W_m2K": Key(float, REQUIRED, "convection coefficient, W/(m^2 K)", non_negative),
                   "air_temperature_K": Key(_VALUE, REQUIRED, "ambient temperature, K (number or table)",
                                            positive)},
}

REFERENCE = {
    "solution": Key(str, REQUIRED, "slab_step (conduction into a slab from a suddenly heated face, section 4.4)",
                    one_of("slab_step")),
    "length_m": Key(float, REQUIRED, "slab length, m", positive),
    "initial_K": Key(float, REQUIRED, "initial temperature, K", positive),
    "imposed_K": Key(float, REQUIRED, "temperature imposed on x = 0, K", positive),
}

#: Temperatures above this (K) stop a run: no solid stays solid there; it flags an unstable solve.
MAX_TEMPERATURE_K = 1e5

TIME = {
    "end_s": Key(float, REQUIRED, "end time, s", positive),
    "dt_s": Key(float, REQUIRED, "(largest) time step, s (at most end_s)", positive),
    "dt_initial_s": Key(float, None, "first time step, s (grows by 'growth' up to dt_s)", positive),
    "growth": Key(float, 1.0, "time-step growth factor per step, >= 1", at_least(1.0)),
    "capacity_matrix": Key(str, "consistent", "consistent | lumped (row-sum) capacity matrix",
                           one_of("consistent", "lumped")),
    "max_steps": MAX_STEPS,
}

INITIAL = {"temperature_K": Key(float, 293.15, "initial temperature, K", positive)}


class _Thermal(MeshAnalysis):
    material_keys: ClassVar[tuple[str, ...]] = (*ALWAYS, "conductivity_W_mK")
    bc_types = THERMAL_BCS
    problem: ThermalProblem

    def check(self) -> None:
        super().check()
        fill_from_preset(self.case, self.material_keys)
        require(self.case, self.material_keys[len(ALWAYS):])
        for bc in self.case.bcs:
            for key in ("value_K", "value_W_m2", "air_temperature_K"):
                if key in bc:
                    time_value(bc[key], f"{bc['where']} {key}", self.case.src)

    def build_conditions(self) -> None:
        self._temps, self._fluxes, self._convs = [], [], []
        src = self.case.src
        for bc in self.case.bcs:
            where = bc["where"]
            if bc["type"] == "temperature":
                self._temps.append(NodalValue(self.regions(bc, True), time_value(bc["value_K"], where, src)))
            elif bc["type"] == "heat_flux":
                self._fluxes.append(BoundaryFlux(self.regions(bc, False), time_value(bc["value_W_m2"], where, src)))
            else:
                self._convs.append(Convection(self.regions(bc, False), bc["h_W_m2K"],
                                              time_value(bc["air_temperature_K"], where, src)))

    def build_model(self) -> None:
        m = self.case["material"]
        lumped = self.case.get("time").get("capacity_matrix") == "lumped"
        self.problem = ThermalProblem(self.bb, m.get("density_kg_m3") or 1.0, m.get("heat_capacity_J_kgK") or 1.0,
                                      m["conductivity_W_mK"], self._temps, self._fluxes, self._convs,
                                      lumped_capacity=lumped, **solver_options(self.case.get("solver")))
        self._max_err = 0.0
        self._at_points: tuple[np.ndarray, np.ndarray] | None = None
        ref = self.case.get("reference")
        self._exact = None
        if ref and self.case.probes:  # the exact column at the probes only, sin(k_n x) once
            alpha = m["conductivity_W_mK"] / ((m.get("density_kg_m3") or 1.0) * (m.get("heat_capacity_J_kgK") or 1.0))
            self._exact = SlabStepSeries(self.probe_points()[:, 0], ref["length_m"], alpha, ref["initial_K"],
                                         ref["imposed_K"])

    def point_values(self, temp: np.ndarray) -> np.ndarray:
        """The temperature at the material points (m,), K, computed once per field: the physical
        check, the history row and the metrics of a step share it."""
        if self._at_points is None or self._at_points[0] is not temp:
            self._at_points = (temp, self.bb.sf.interpolate(temp))
        return self._at_points[1]

    def describe(self) -> str:
        return f"{self.name}, {len(self.case.bcs)} boundary conditions, {len(self.case.probes)} probes"

    def check_physical(self, temp: np.ndarray, when: str) -> None:
        """SolverError when the field leaves (0, MAX_TEMPERATURE_K] at a node or a material point.

        Linear conduction has no floor at 0 K: strong cooling fluxes, or the undershoot of
        the consistent capacity matrix at very small time steps, can drive it below. Such
        a result is not a temperature; the run stops with where and when instead.
        """
        at_points = self.point_values(temp)
        low, high = min(float(temp.min()), float(at_points.min())), max(float(temp.max()), float(at_points.max()))
        if not (np.isfinite(low) and np.isfinite(high)):  # a NaN propagates into min and max
            raise SolverError(f"non-finite temperature at {when}")
        if low <= 0.0:
            where = self._where(at_points, temp, np.argmin)
            raise SolverError(f"temperature {low:.4g} K at {where}, below absolute zero, at {when}: the linear "
                              f"model is outside its range ({self.range_advice})")
        if high > MAX_TEMPERATURE_K:
            where = self._where(at_points, temp, np.argmax)
            raise SolverError(f"temperature {high:.4g} K at {where}, above {MAX_TEMPERATURE_K:g} K, at {when}: "
                              "the solution is unstable or the loads are unphysical")

    #: what can drive linear conduction out of its range, for the messages
    range_advice = "boundary fluxes or temperatures too strong for the body"

    def _where(self, at_points: np.ndarray, temp: np.ndarray, pick) -> str:
        if pick(np.concatenate([temp, at_points])) < temp.size:
            a = int(pick(temp))
            return f"node {a} ({', '.join(f'{v:.4g}' for v in self.disc.nodes[a])} m)"
        q = int(pick(at_points))
        return f"material point {q} ({', '.join(f'{v:.4g}' for v in self.disc.points.x[q])} m)"

    # -- outputs -------------------------------------------------------------------------
    def history_columns(self) -> list[str]:
        names = [p["name"] for p in self.case.probes]
        cols = [f"T_K:{n}" for n in names]
        if self.case.get("reference"):
            cols += [f"T_exact_K:{n}" for n in names]
        return cols + ["T_max_K", "T_min_K"]

    def history_row(self, step: Step) -> list[float]:
        temp = step.state
        values = self.probe_sf.interpolate(temp) if self.probe_sf is not None else np.zeros(0)
        row = values.tolist()
        if self._exact is not None:
            exact = self._exact(step.time_s)
            row += exact.tolist()
            if step.time_s > 0:
                self._max_err = max(self._max_err, float(np.abs(values - exact).max()))
        at_points = self.point_values(temp)
        return row + [float(at_points.max()), float(at_points.min())]

    def frame(self, step: Step) -> FieldFrame:
        temp = step.state
        disc, sf = self.disc, self.bb.sf
        flux = -self.case["material"]["conductivity_W_mK"] * sf.gradient(temp)
        return FieldFrame(step.time_s, disc.points.x,
                          {"T_K": self.point_values(temp), "heat_flux_W_m2": flux, "weight_m3": disc.points.weight,
                           "h_m": disc.points.h},
                          disc.nodes, disc.simplices, {"T_K": self.node_sf.interpolate(temp)})

    def metrics(self, last: Step | None) -> dict[str, float]:
        out: dict[str, float] = {}
        ref = self.case.get("reference")
        if ref:
            out["max_probe_error_K"] = self._max_err
            out["max_probe_error_percent_of_rise"] = 100.0 * self._max_err / abs(ref["imposed_K"] - ref["initial_K"])
        if last is not None:
            at_points = self.point_values(last.state)
            out["final_T_max_K"] = float(at_points.max())
            out["final_T_min_K"] = float(at_points.min())
        return out

    def plots(self, history: Any, last: Step | None) -> list[PlotRequest]:
        out = []
        cols = ["time_s", *self.history_columns()]
        probe_cols = [c for c in cols if c.startswith("T_") and ":" in c]
        sel = [0] + [cols.index(c) for c in probe_cols]
        if len(history) > 1 and probe_cols:
            out.append(PlotRequest("temperature_history.png", "history", {
                "columns": [cols[j] for j in sel], "history": history[:, sel], "ylabel": "temperature [K]",
                "title": f"{self.case.name}: probe temperatures"}))
        if last is not None and self.disc.dim <= 2:
            values = self.node_sf.interpolate(last.state)
            title = f"{self.case.name}: temperature at t = {last.time_s:g} s"
            if self.disc.dim == 1:
                out.append(PlotRequest("temperature_final.png", "profile", {
                    "x": self.disc.nodes[:, 0], "values": values, "label": "T [K]", "title": title}))
            else:
                out.append(PlotRequest("temperature_final.png", "field", {
                    "nodes": self.disc.nodes, "simplices": self.disc.simplices, "values": values, "label": "T [K]",
                    "title": title, "axis_names": self.axis_names(),
                    "mirror": self.disc.kind == "axisymmetric"}))
        return out


@register
class ThermalSteady(_Thermal):
    """Steady conduction ``(K + H) T = f + H_air`` (section 4.4)."""

    name = "thermal_steady"
    description = "steady linear heat conduction"
    sections: ClassVar = {"geometry": GEOMETRY, "basis": BASIS, "reference": REFERENCE, "solver": SOLVER}
    arrays: ClassVar = {"probe": PROBE}

    def steps(self) -> Iterator[Step]:
        temp = self.problem.steady()
        yield Step(0, 0.0, temp)  # written first, so that a failed check below leaves the field to inspect
        self.check_physical(temp, "the steady solution")


@register
class ThermalTransient(_Thermal):
    """Transient conduction, backward Euler with optional graded steps (section 4.4)."""

    name = "thermal_transient"
    description = "transient linear heat conduction (backward Euler)"
    sections: ClassVar = {"geometry": GEOMETRY, "basis": BASIS, "reference": REFERENCE, "initial": INITIAL,
                          "time": TIME, "solver": SOLVER, "checkpoint": CHECKPOINT}
    required_sections = ("geometry", "time")
    supports_restart = True
    material_keys: ClassVar = (*ALWAYS, "density_kg_m3", "conductivity_W_mK", "heat_capacity_J_kgK")

    range_advice = ("boundary fluxes or temperatures too strong for the body, or time steps so small that "
                    "the consistent capacity matrix undershoots: try [time] capacity_matrix = \"lumped\" or a "
                    "larger dt_initial_s")

    def check(self) -> None:
        super().check()
        self._n_steps = check_time(self.case, self.case["time"])

    @property
    def total_steps(self) -> int:
        return self._n_steps

    def _times(self) -> np.ndarray:
        tcfg = self.case["time"]
        times = time_grid(tcfg["end_s"], tcfg["dt_s"], tcfg["dt_initial_s"], tcfg["growth"])
        self._n_steps = len(times) - 1
        return times

    def steps(self, start: Step | None = None) -> Iterator[Step]:
        times = self._times()
        if start is None:
            first = np.full(self.disc.n_nodes, self.case["initial"]["temperature_K"])
            first[self.problem.fixed] = self.problem.fixed_values(0.0)
            yield Step(0, 0.0, first)
            begin = 0
        else:  # a restart: backward Euler needs only the last field; the grid is the same
            first, begin = start.state, start.index
        for index, (t, temp) in enumerate(self.problem.transient(first, times[begin:], begin + 1), start=begin + 1):
            self.check_physical(temp, f"step {index} (t = {t:.6g} s)")
            yield Step(index, t, temp)

    # -- restart (docs/architecture.md) ---------------------------------------------------
    def checkpoint_state(self, step: Step) -> dict[str, CheckpointValue]:
        """The nodal temperatures (K), the step and time, and the running probe-error maximum (K)."""
        return {"T_K": np.array(step.state, dtype=float), "step": int(step.index), "time_s": float(step.time_s),
                "max_probe_error_K": float(self._max_err)}

    def restore(self, state: dict[str, CheckpointValue]) -> Step:
        times = self._times()
        temp, index = state.get("T_K"), state.get("step")
        if not isinstance(temp, np.ndarray) or temp.shape != (self.disc.n_nodes,) or not np.all(np.isfinite(temp)):
            raise InputError(f"checkpoint of {self.case.name}: T_K is not {self.disc.n_nodes} finite nodal "
                             "temperatures: run without --restart")
        if not isinstance(index, int) or not 0 <= index < len(times):
            raise InputError(f"checkpoint of {self.case.name}: step {index!r} is not a step of the time grid "
                             f"(0 to {len(times) - 1}): run without --restart")
        self._max_err = float(state.get("max_probe_error_K", 0.0))
        return Step(index, float(times[index]), temp.astype(float))
