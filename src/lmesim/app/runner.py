"""Build a run from a validated case and execute it, writing the run directory.

``prepare`` does everything that can fail on bad input (geometry, basis,
regions, probes) before any output exists; ``execute`` then solves and writes.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from lmesim import __version__
from lmesim.analyses.material_point import run_point_case
from lmesim.basis.body import BodyBasis, locate
from lmesim.basis.lme import BasisError, ShapeFunctions
from lmesim.geometry.discretization import Discretization, GeometryError
from lmesim.geometry.meshfile import read_mesh
from lmesim.geometry.nodesets import grid_nodes, rz_section_nodes
from lmesim.geometry.regions import boundary_point_mask, node_mask
from lmesim.io.case import Case, CaseError, load_case, time_value
from lmesim.io.plots import plot_field, plot_history, plot_profile
from lmesim.io.results import RunDirectory
from lmesim.physics.analytic import slab_step_temperature
from lmesim.physics.conditions import (
    BoundaryFlux,
    Convection,
    NodalValue,
    Traction,
    time_grid,
)
from lmesim.physics.elasticity import displacement_gradient, stress, von_mises
from lmesim.solvers.elastic import ElasticProblem
from lmesim.solvers.linear import SolverError
from lmesim.solvers.thermal import ThermalProblem

log = logging.getLogger(__name__)

#: Errors that mean "bad input": reported in one line with exit code 2.
INPUT_ERRORS = (CaseError, GeometryError, BasisError)


@dataclass
class Setup:
    """Everything a run needs, built and checked before any output is written."""

    case: Case
    disc: Discretization
    bb: BodyBasis | None = None
    problem: Any = None
    probes: ShapeFunctions | None = None
    node_values: ShapeFunctions | None = None


def _nodes(case: Case) -> tuple[np.ndarray, np.ndarray | None]:
    g = case["geometry"]
    shape = g["shape"]
    if shape == "mesh":
        return read_mesh(g["file"])
    if shape == "rz_section":
        return rz_section_nodes(g["r_inner_m"], g["r_outer_m"], g["z0_m"], g["length_m"],
                                g["divisions"], g["perturbation"], g["seed"]), None
    origin = g["origin_m"] if g["origin_m"] is not None else [0.0] * len(g["size_m"])
    return grid_nodes(origin, g["size_m"], g["divisions"], g["perturbation"], g["seed"]), None


def _matrix(value: Any, dim: int, where: str, src: str) -> np.ndarray:
    try:
        amap = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        amap = np.zeros(0)
    if amap.shape != (dim, dim):
        raise CaseError(f"{src}: {where} = {value!r} must be a {dim} x {dim} matrix of numbers")
    return amap


def _affine_component(amap: np.ndarray, i: int):
    """u_i(x) = ((A - I) x)_i, for the displacement patch test."""
    row = amap[i] - np.eye(amap.shape[0])[i]
    return lambda x, t: x @ row


def _components(disc: Discretization) -> list[str]:
    """Displacement component names: r, z (axisymmetric) or x, y, z (planar)."""
    return ["r", "z"] if disc.kind == "axisymmetric" else ["x", "y", "z"][: disc.dim]


def prepare(case: Case, build_basis: bool = True) -> Setup:
    """Build the discretisation, basis and problem; raise an input error on bad input."""
    src = str(case.path)
    g = case["geometry"]
    nodes, simplices = _nodes(case)
    try:
        disc = Discretization.build(nodes, simplices, g["kind"], g["points_per_simplex"])
    except GeometryError as exc:
        raise CaseError(f"{src}: [geometry] {exc}") from None
    setup = Setup(case, disc)
    comps = _components(disc)
    for probe in case.probes:
        if len(probe["point"]) != disc.dim:
            raise CaseError(f"{src}: [[probe]] {probe['name']!r} point must have {disc.dim} coordinates")
    bc_objects = []
    for bc in case.bcs:
        where = bc["where"]
        try:
            nodes_in = node_mask(disc, bc["region"])
            points_in = boundary_point_mask(disc, bc["region"])
        except GeometryError as exc:
            raise CaseError(f"{src}: {where}: {exc}") from None
        if bc["type"] in ("temperature", "displacement"):
            if not nodes_in.any():
                raise CaseError(f"{src}: {where}: region {bc['region']!r} contains no node")
        elif not points_in.any():
            raise CaseError(f"{src}: {where}: region {bc['region']!r} contains no boundary facet")
        if bc["type"] == "affine_displacement":
            amap = _matrix(bc["map"], disc.dim, f"{where} map", src)
            for i in range(disc.dim):
                bc_objects.append(NodalValue(nodes_in, _affine_component(amap, i), i))
            continue
        if bc["type"] == "temperature":
            bc_objects.append(NodalValue(nodes_in, time_value(bc["value_K"], where, src)))
        elif bc["type"] == "heat_flux":
            bc_objects.append(BoundaryFlux(points_in, time_value(bc["value_W_m2"], where, src)))
        elif bc["type"] == "convection":
            bc_objects.append(Convection(points_in, bc["h_W_m2K"],
                                         time_value(bc["air_temperature_K"], where, src)))
        else:
            unit = "m" if bc["type"] == "displacement" else "Pa"
            given = {c for c in "xyzr" if bc[f"{c}_{unit}"] is not None}
            bad = given - set(comps)
            if bad:
                raise CaseError(f"{src}: {where}: component(s) {sorted(bad)} do not exist here "
                                f"(use {', '.join(f'{c}_{unit}' for c in comps)})")
            if not given:
                raise CaseError(f"{src}: {where}: give at least one of "
                                f"{', '.join(f'{c}_{unit}' for c in comps)}")
            if bc["type"] == "displacement":
                for i, c in enumerate(comps):
                    if c in given:
                        bc_objects.append(NodalValue(nodes_in, time_value(bc[f"{c}_m"], where, src), i))
            else:
                bc_objects.append(Traction(points_in, [
                    time_value(bc[f"{c}_Pa"], where, src) if c in given else 0.0 for c in comps]))
    if case.probes:
        host = locate(disc, np.array([p["point"] for p in case.probes], dtype=float))
        if np.any(host < 0):
            bad = case.probes[int(np.flatnonzero(host < 0)[0])]
            raise CaseError(f"{src}: [[probe]] {bad['name']!r} point {bad['point']} m lies outside the body")
    if not build_basis:
        return setup
    b = case["basis"]
    try:
        bb = BodyBasis.build(disc, b["gamma"], b["support_tol"], b["newton_tol"], b["gradient_correction"])
    except BasisError as exc:
        raise CaseError(f"{src}: [basis] {exc}") from None
    setup.bb = bb
    if case.probes:
        try:
            setup.probes = bb.probe_shape_functions(np.array([p["point"] for p in case.probes], dtype=float))
        except BasisError as exc:
            raise CaseError(f"{src}: [[probe]] {exc}") from None
    setup.node_values = _node_operator(bb)
    m = case["material"]
    if case.analysis.startswith("thermal"):
        density = m["density_kg_m3"] or 1.0
        capacity = m["heat_capacity_J_kgK"] or 1.0
        temps = [o for o in bc_objects if isinstance(o, NodalValue)]
        fluxes = [o for o in bc_objects if isinstance(o, BoundaryFlux)]
        convs = [o for o in bc_objects if isinstance(o, Convection)]
        lumped = case["time"].get("capacity_matrix") == "lumped"
        setup.problem = ThermalProblem(bb, density, capacity, m["conductivity_W_mK"], temps, fluxes, convs,
                                       lumped_capacity=lumped)
    else:
        disps = [o for o in bc_objects if isinstance(o, NodalValue)]
        tracts = [o for o in bc_objects if isinstance(o, Traction)]
        setup.problem = ElasticProblem(bb, m["young_Pa"], m["poisson"], disps, tracts)
    return setup


def _node_operator(bb: BodyBasis) -> ShapeFunctions:
    """Shape functions at the nodes themselves (nudged into a host simplex)."""
    disc = bb.disc
    host = np.full(disc.n_nodes, -1, dtype=np.int64)
    for v in range(disc.dim + 1):
        host[disc.simplices[:, v]] = np.arange(len(disc.simplices))
    verts = disc.simplices[host]
    centroid = disc.nodes[verts].mean(axis=1)
    inside = disc.nodes + 1e-9 * (centroid - disc.nodes)
    return bb.basis.evaluate(inside, disc.simplex_h[host], required=verts)


def execute(setup: Setup, out: str | Path, progress: bool = True) -> dict[str, Any]:
    """Solve and write the run directory; returns the summary (also on failure)."""
    case = setup.case
    if case.analysis.startswith("thermal"):
        return _run_thermal(setup, Path(out), progress)
    return _run_elastic(setup, Path(out))


def _base_summary(setup: Setup) -> dict[str, Any]:
    disc = setup.disc
    counts = setup.bb.sf.neighbour_counts()
    return {"case": setup.case.name, "analysis": setup.case.analysis, "case_file": str(setup.case.path),
            "lmesim_version": __version__, "n_nodes": disc.n_nodes,
            "n_material_points": disc.points.count, "kind": disc.kind,
            "mean_neighbours": float(counts.mean()), "gamma": setup.bb.basis.gamma,
            "gradient_correction": setup.bb.correction}


def _run_thermal(setup: Setup, out: Path, progress: bool) -> dict[str, Any]:
    case, disc, bb, problem = setup.case, setup.disc, setup.bb, setup.problem
    ref = case["reference"]
    names = [p["name"] for p in case.probes]
    columns = [f"T_K:{n}" for n in names]
    if ref:
        alpha = case["material"]["conductivity_W_mK"] / (case["material"]["density_kg_m3"]
                                                         * case["material"]["heat_capacity_J_kgK"])
        columns += [f"T_exact_K:{n}" for n in names]
    columns += ["T_max_K", "T_min_K"]
    run = RunDirectory(out, columns)
    probe_x = np.array([p["point"] for p in case.probes], dtype=float).reshape(-1, disc.dim)
    summary = _base_summary(setup)
    metrics: dict[str, float] = {}
    max_err = 0.0

    def record(t: float, temp: np.ndarray) -> None:
        nonlocal max_err
        values = list(setup.probes.interpolate(temp)) if setup.probes is not None else []
        row = list(values)
        if ref:
            exact = slab_step_temperature(probe_x[:, 0], t, ref["length_m"], alpha, ref["initial_K"],
                                          ref["imposed_K"]) if t > 0 else np.full(len(probe_x), ref["initial_K"])
            row += list(exact)
            if t > 0:
                max_err = max(max_err, float(np.abs(np.asarray(values) - exact).max()))
        at_points = bb.sf.interpolate(temp)
        row += [float(at_points.max()), float(at_points.min())]
        run.record(t, row)

    def frame(t: float, temp: np.ndarray) -> None:
        flux = -case["material"]["conductivity_W_mK"] * bb.sf.gradient(temp)
        run.write_fields(t, disc.nodes, disc.simplices, {"T_K": setup.node_values.interpolate(temp)},
                         disc.points.x, {"T_K": bb.sf.interpolate(temp), "heat_flux_W_m2": flux,
                                         "weight_m3": disc.points.weight, "h_m": disc.points.h})

    status, message, steps = "completed", "", 0
    if case.analysis == "thermal_steady":
        temp = problem.steady()
        record(0.0, temp)
        frame(0.0, temp)
        times = np.array([0.0])
    else:
        tcfg = case["time"]
        times = time_grid(tcfg["end_s"], tcfg["dt_s"], tcfg["dt_initial_s"], tcfg["growth"])
        initial = np.full(disc.n_nodes, case["initial"]["temperature_K"])
        initial[problem.fixed] = problem.fixed_values(0.0)
        temp = initial
        every = case["output"]["field_every"] or max(1, (len(times) - 1) // 20)
        record(0.0, initial)
        frame(0.0, initial)
        bar = tqdm(total=len(times) - 1, desc=case.name, unit="step", disable=not progress, leave=False)
        try:
            for step, (t, latest) in enumerate(problem.transient(initial, times), start=1):
                if not np.all(np.isfinite(latest)):
                    raise SolverError(f"non-finite temperature at t = {t:g} s (step {step})")
                temp, steps = latest, step
                record(t, temp)
                if step % every == 0 or step == len(times) - 1:
                    frame(t, temp)
                bar.update()
        except SolverError as exc:
            status, message = "failed", f"{exc} (kept the results up to step {steps})"
        finally:
            bar.close()
    if ref:
        rise = abs(ref["imposed_K"] - ref["initial_K"])
        metrics["max_probe_error_K"] = max_err
        metrics["max_probe_error_percent_of_rise"] = 100.0 * max_err / rise
    at_points = bb.sf.interpolate(temp)
    metrics["final_T_max_K"] = float(at_points.max())
    metrics["final_T_min_K"] = float(at_points.min())
    if case["output"]["plots"]:
        hist = run.history()
        probe_cols = [c for c in run.columns if c.startswith("T_") and ":" in c]
        sel = [0] + [run.columns.index(c) for c in probe_cols]
        if len(hist) > 1:
            plot_history(run.plots / "temperature_history.png", [run.columns[j] for j in sel],
                         hist[:, sel], "temperature [K]", f"{case.name}: probe temperatures")
        _plot_final(run.plots / "temperature_final.png", disc, setup.node_values.interpolate(temp),
                    "T [K]", f"{case.name}: temperature at t = {times[-1]:g} s")
    summary.update(steps=steps, end_time_s=float(times[-1]) if status == "completed" else None,
                   metrics=metrics, message=message)
    return run.finish(status, summary)


def _plot_final(path: Path, disc: Discretization, values: np.ndarray, label: str, title: str,
                displaced: np.ndarray | None = None) -> None:
    names = ("r [m]", "z [m]") if disc.kind == "axisymmetric" else ("x [m]", "y [m]")
    if disc.dim == 1:
        plot_profile(path, disc.nodes[:, 0], values, label, title)
    elif disc.dim == 2:
        plot_field(path, disc.nodes, disc.simplices, values, label, title, displaced, names)


def _run_elastic(setup: Setup, out: Path) -> dict[str, Any]:
    case, disc, bb, problem = setup.case, setup.disc, setup.bb, setup.problem
    comps = _components(disc)
    names = [p["name"] for p in case.probes]
    columns = [f"u_{c}_m:{n}" for n in names for c in comps] + ["u_max_m", "von_mises_max_Pa"]
    run = RunDirectory(out, columns)
    summary = _base_summary(setup)
    m = case["material"]
    u = problem.solve()
    sig = stress(displacement_gradient(bb, u), m["young_Pa"], m["poisson"])
    vm = von_mises(sig)
    u_nodes = setup.node_values.interpolate(u)
    probe_u = setup.probes.interpolate(u).ravel().tolist() if setup.probes is not None else []
    umax = float(np.linalg.norm(u_nodes, axis=1).max())
    run.record(0.0, [*probe_u, umax, float(vm.max())])
    reactions = problem.reactions(u)
    run.write_fields(0.0, disc.nodes, disc.simplices, {"u_m": u_nodes, "reaction_N": reactions},
                     disc.points.x, {"u_m": bb.sf.interpolate(u), "stress_Pa": sig, "von_mises_Pa": vm,
                                     "weight_m3": disc.points.weight, "h_m": disc.points.h})
    if case["output"]["plots"] and disc.dim == 2:
        scale = 0.1 * np.ptp(disc.nodes, axis=0).max() / max(umax, 1e-300)
        node_vm = _nodal_average(disc, vm)
        _plot_final(run.plots / "von_mises.png", disc, node_vm, "von Mises [Pa]",
                    f"{case.name}: von Mises stress, displacement x{scale:.3g}", disc.nodes + scale * u_nodes)
    metrics = {"max_displacement_m": umax, "max_von_mises_Pa": float(vm.max())}
    ref = case["reference"]
    if ref and ref["solution"] == "affine":
        amap = _matrix(ref["map"], disc.dim, "[reference] map", str(case.path))
        f = displacement_gradient(bb, u)[:, : disc.dim, : disc.dim] + np.eye(disc.dim)
        w = disc.points.weight
        err = np.sqrt(np.sum(w[:, None, None] * (f - amap) ** 2) / (w.sum() * np.sum(amap**2)))
        metrics["F_error_L2_relative"] = float(err)
    for i, c in enumerate(comps):
        metrics[f"reaction_{c}_N"] = float(reactions[problem.fixed[:, i], i].sum())
    summary.update(steps=1, end_time_s=0.0, metrics=metrics, message="")
    return run.finish("completed", summary)


def _nodal_average(disc: Discretization, values: np.ndarray) -> np.ndarray:
    """Average of material-point values over the simplices around each node (for plots)."""
    per_simplex = np.bincount(disc.points.simplex, values, minlength=len(disc.simplices))
    per_simplex /= np.bincount(disc.points.simplex, minlength=len(disc.simplices))
    total = np.zeros(disc.n_nodes)
    count = np.zeros(disc.n_nodes)
    for v in range(disc.dim + 1):
        np.add.at(total, disc.simplices[:, v], per_simplex)
        np.add.at(count, disc.simplices[:, v], 1.0)
    return total / count


def run_case(path: str | Path, out: str | Path, overrides: dict | None = None,
             progress: bool = True) -> dict[str, Any]:
    """Validate, prepare and run a case file (the API behind ``lmesim run``)."""
    case = load_case(path, overrides)
    if case.analysis == "material_point":
        return run_point_case(case, out)
    setup = prepare(case)
    return execute(setup, out, progress)


def check_case(path: str | Path, overrides: dict | None = None) -> Case:
    """Validate a case file, its geometry, regions and probes, without solving."""
    case = load_case(path, overrides)
    if case.analysis != "material_point":
        prepare(case, build_basis=False)
    return case
