"""Small-strain linear elasticity: ``elastic_static`` (plane strain, axisymmetric, 3D).

Outputs (docs/outputs.md): history columns ``u_<c>_m:<probe>``, ``u_max_m``,
``von_mises_max_Pa``; node fields ``u_m``, ``reaction_N``; point fields ``u_m``,
``stress_Pa``, ``von_mises_Pa``; metrics ``max_displacement_m``, ``max_von_mises_Pa``,
``reaction_<c>_N`` (sum over the constrained dofs of component c) and, with an
``affine`` reference (patch test, section 4.1), ``F_error_L2_relative``; plot
``von_mises.png``. Units: m, Pa, N (axisymmetric: whole ring).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np

from lmesim.analyses.base import Step, register
from lmesim.analyses.common import GEOMETRY, MECHANICAL_BASIS, PROBE, REGION, MeshAnalysis, nodal_average
from lmesim.analyses.material_keys import ALWAYS, fill_from_preset, require
from lmesim.analyses.solver_keys import SOLVER, solver_options
from lmesim.core.case import time_value
from lmesim.core.errors import SolverError
from lmesim.core.outputs import FieldFrame, PlotRequest
from lmesim.core.schema import REQUIRED, Key, label, one_of
from lmesim.physics.conditions import NodalValue, Traction
from lmesim.physics.elasticity import displacement_gradient, von_mises
from lmesim.solvers.elastic import ElasticProblem, RigidPlaten

log = logging.getLogger(__name__)

#: Largest displacement gradient accepted without a warning by the small-strain model.
SMALL_STRAIN_LIMIT = 0.05

_VALUE = float  # a static analysis has no time: numbers only, no {times_s, values} tables
ELASTIC_BCS = {
    "displacement": {"region": REGION,
                     **{f"{c}_m": Key(_VALUE, None, f"displacement component {c}, m") for c in "xyzr"}},
    "affine_displacement": {"region": REGION,
                            "map": Key(list, REQUIRED, "matrix A (d x d): nodes move to A x, u = (A - I) x")},
    "traction": {"region": REGION, **{f"{c}_Pa": Key(_VALUE, None, f"traction component {c}, Pa") for c in "xyzr"}},
    "rigid_platen": {"region": REGION,
                     "name": Key(str, REQUIRED, "platen name, used in history.csv columns and metrics", label),
                     "component": Key(str, REQUIRED, "the displacement component the platen's nodes share: x, y, z "
                                      "(planar) or r, z (axisymmetric)"),
                     "force_N": Key(_VALUE, None, "total force on the platen's nodes along component, N "
                                    "(planar 2D: per metre of depth; axisymmetric: whole ring)"),
                     "displacement_m": Key(_VALUE, None, "platen displacement along component, m")},
}

REFERENCE = {
    "solution": Key(str, REQUIRED, "affine (patch test, section 4.1)", one_of("affine")),
    "map": Key(list, REQUIRED, "the map A of x -> A x (d x d)"),
}


def _matrix(case, value: Any, dim: int, where: str) -> np.ndarray:
    ok = (isinstance(value, list) and len(value) == dim and all(
        isinstance(row, list) and len(row) == dim and all(isinstance(v, int | float) and not isinstance(v, bool)
                                                          for v in row) for row in value))
    if not ok:
        raise case.error(f"{where} = {value!r} must be a {dim} x {dim} matrix of numbers")
    return np.asarray(value, dtype=float)


def _affine_component(amap: np.ndarray, i: int):
    """u_i(x) = ((A - I) x)_i, for the displacement patch test."""
    row = amap[i] - np.eye(amap.shape[0])[i]
    return lambda x, t: x @ row


@register
class ElasticStatic(MeshAnalysis):
    """Static small-strain elasticity ``K u = f`` with displacement and traction conditions."""

    name = "elastic_static"
    description = "static small-strain linear elasticity"
    sections: ClassVar = {"geometry": GEOMETRY, "basis": MECHANICAL_BASIS, "reference": REFERENCE, "solver": SOLVER}
    arrays: ClassVar = {"probe": PROBE}
    material_keys: ClassVar = (*ALWAYS, "young_Pa", "poisson")
    bc_types = ELASTIC_BCS
    problem: ElasticProblem

    def check(self) -> None:
        super().check()
        fill_from_preset(self.case, self.material_keys)
        require(self.case, self.material_keys[len(ALWAYS):])

    def describe(self) -> str:
        return f"{self.name}, {len(self.case.bcs)} boundary conditions, {len(self.case.probes)} probes"

    def build_conditions(self) -> None:
        case, disc = self.case, self.disc
        comps = self.components()
        self._disps, self._tracts, self._platens = [], [], []
        prescribed: list[tuple[str, np.ndarray, int]] = []  # (where, nodes, component) of displacements
        platens: list[tuple[str, str, np.ndarray, int]] = []
        for bc in case.bcs:
            where = bc["where"]
            if bc["type"] == "rigid_platen":
                nodes_in, i, drive, value = self.platen_condition(bc, {p.name for p in self._platens})
                self._platens.append(RigidPlaten(bc["name"], nodes_in, i, **{drive: value}))
                platens.append((where, bc["name"], nodes_in, i))
                continue
            if bc["type"] == "affine_displacement":
                nodes_in = self.regions(bc, True)
                amap = _matrix(case, bc["map"], disc.dim, f"{where} map")
                for i in range(disc.dim):
                    self._disps.append(NodalValue(nodes_in, _affine_component(amap, i), i))
                    prescribed.append((where, nodes_in, i))
                continue
            unit = "m" if bc["type"] == "displacement" else "Pa"
            given = self.given_components(bc, unit)
            if bc["type"] == "displacement":
                nodes_in = self.regions(bc, True)
                self.check_axis_displacement(bc, nodes_in)
                for i, c in enumerate(comps):
                    if c in given:
                        self._disps.append(NodalValue(nodes_in, time_value(bc[f"{c}_m"], where, case.src), i))
                        prescribed.append((where, nodes_in, i))
            else:
                self._tracts.append(Traction(self.regions(bc, False), [
                    time_value(bc[f"{c}_Pa"], where, case.src) if c in given else 0.0 for c in comps]))
        if self.axis_nodes().any():  # u_r = 0 on the axis (first: a [[bc]] r_m = 0 there agrees with it)
            self._disps.insert(0, NodalValue(self.axis_nodes(), 0.0, 0))
            prescribed.append((self.AXIS_CONDITION, self.axis_nodes(), 0))
        self.check_platen_clashes(platens, prescribed)
        ref = case.get("reference")
        if ref:
            self._amap = _matrix(case, ref["map"], disc.dim, "[reference] map")

    def build_model(self) -> None:
        m = self.case["material"]
        try:
            self.problem = ElasticProblem(self.bb, m["young_Pa"], m["poisson"], self._disps, self._tracts,
                                          self._platens, **solver_options(self.case.get("solver")),
                                          volumetric=self.case["basis"]["volumetric"])
        except ValueError as exc:
            raise self.case.error(f"[[bc]] rigid_platen: {exc}") from None

    def steps(self) -> Iterator[Step]:
        u = self.problem.solve()
        grad_u = displacement_gradient(self.bb, u)
        with np.errstate(over="ignore", invalid="ignore"):
            sig = self.problem.stress(grad_u)
        u_nodes = self.node_sf.interpolate(u)
        with np.errstate(over="ignore", invalid="ignore"):
            sizes = [np.linalg.norm(u_nodes, axis=1), von_mises(sig), grad_u]
        if not all(np.all(np.isfinite(v)) for v in (u, sig, *sizes)):
            raise SolverError("elastic solve: the displacements or stresses overflow (not finite); check the "
                              "moduli and loads")
        strain = float(np.abs(grad_u).max())
        affine = self.case.get("reference").get("solution") == "affine"  # the patch test maps by design
        if strain > SMALL_STRAIN_LIMIT and not affine:
            self.warnings.append(f"largest displacement gradient {strain:.3g} exceeds {SMALL_STRAIN_LIMIT:g}: "
                                 "outside the small-strain model (results are linear extrapolations)")
            log.warning("%s: %s", self.case.name, self.warnings[-1])
        yield Step(0, 0.0, {"u": u, "stress": sig, "von_mises": sizes[1],
                            "u_nodes": u_nodes, "reactions": self.problem.reactions(u),
                            "platens": self.problem.platen_results(u)})

    # -- outputs -------------------------------------------------------------------------
    def history_columns(self) -> list[str]:
        platens = [bc["name"] for bc in self.case.bcs if bc["type"] == "rigid_platen"]
        return [f"u_{c}_m:{p['name']}" for p in self.case.probes for c in self.components()] + [
            "u_max_m", "von_mises_max_Pa"] + [f"{q}:{n}" for n in platens for q in ("platen_u_m", "platen_force_N")]

    def history_row(self, step: Step) -> list[float]:
        s = step.state
        probe_u = self.probe_sf.interpolate(s["u"]).ravel().tolist() if self.probe_sf is not None else []
        platens = [v for pair in s["platens"].values() for v in pair]
        return [*probe_u, float(np.linalg.norm(s["u_nodes"], axis=1).max()), float(s["von_mises"].max()), *platens]

    def frame(self, step: Step) -> FieldFrame:
        s, disc = step.state, self.disc
        return FieldFrame(step.time_s, disc.points.x,
                          {"u_m": self.bb.sf.interpolate(s["u"]), "stress_Pa": s["stress"],
                           "von_mises_Pa": s["von_mises"], "weight_m3": disc.points.weight, "h_m": disc.points.h},
                          disc.nodes, disc.simplices, {"u_m": s["u_nodes"], "reaction_N": s["reactions"]})

    def metrics(self, last: Step | None) -> dict[str, float]:
        if last is None:
            return {}
        s, disc = last.state, self.disc
        out = {"max_displacement_m": float(np.linalg.norm(s["u_nodes"], axis=1).max()),
               "max_von_mises_Pa": float(s["von_mises"].max())}
        if self.case.get("reference"):
            f = displacement_gradient(self.bb, s["u"])[:, : disc.dim, : disc.dim] + np.eye(disc.dim)
            w = disc.points.weight
            a = self._amap
            out["F_error_L2_relative"] = float(np.sqrt(np.sum(w[:, None, None] * (f - a) ** 2)
                                                       / (w.sum() * np.sum(a**2))))
        for i, c in enumerate(self.components()):
            out[f"reaction_{c}_N"] = float(s["reactions"][self.problem.fixed[:, i], i].sum())
        for name, (u_platen, force) in s["platens"].items():
            out[f"platen_u_m:{name}"] = u_platen
            out[f"platen_force_N:{name}"] = force
        return out

    def plots(self, history: Any, last: Step | None) -> list[PlotRequest]:
        if last is None or self.disc.dim != 2:
            return []
        disc, s = self.disc, last.state
        umax = float(np.linalg.norm(s["u_nodes"], axis=1).max())
        scale = 0.1 * np.ptp(disc.nodes, axis=0).max() / max(umax, 1e-300)
        return [PlotRequest("von_mises.png", "field", {
            "nodes": disc.nodes, "simplices": disc.simplices, "values": nodal_average(disc, s["von_mises"]),
            "label": "von Mises [Pa]", "title": f"{self.case.name}: von Mises stress, displacement x{scale:.3g}",
            "displaced": disc.nodes + scale * s["u_nodes"], "axis_names": self.axis_names(),
                    "mirror": self.disc.kind == "axisymmetric"})]
