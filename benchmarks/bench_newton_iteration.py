"""One Newton iteration of the coupled solver, old path against the reduced fast path (issue 15).

The problem is the body of ``benchmarks/bench_coupled.py``: a P265GH cylinder, axisymmetric,
conduction on, one material point per triangle, gamma 1.8, strained 0.5 % into plasticity.
The basis and the pattern are built under ``kernel_policy("numba")`` as the coupled analysis
builds them (the numpy twins would be chosen below 150,000 point-node pairs). Constraints as
in a platen test: axial u and T held at z = 0, the axial u of the top nodes tied to one
force-driven master (a rigid platen). One iteration is timed as

* evaluation: constitutive update and residual (``CoupledBody.evaluate(tangent=False)``),
  the update alone beside it;
* tangent assembly: ``CoupledBody.tangent_data`` (the pattern's data);
* reduction: old ``pattern.matrix`` + ``T^T K T`` (scipy products, as ``solvers/coupled.py``)
  + the scaling ``S K S`` of ``newton._scaled_solve``; new ``ReducedTangent.scaled_values``
  (a precomputed map into PARDISO's upper-triangle CSR);
* factorisation: old ``PardisoSolver.factorize`` (pypardiso: analysis and factorisation every
  time); new phase 22 only on the analysis kept by ``ReducedTangent`` (per ordering, and in
  single precision refined in double);
* solve: the solve with its residual check.

Best of ``--repeat`` runs, wall time and process CPU time (both cores: the machine is shared).
Run: ``python benchmarks/bench_newton_iteration.py [--sizes 1e4] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import scipy.sparse as sp

from lmesim.basis.body import BodyBasis
from lmesim.core.fields import FieldStore
from lmesim.core.jit import kernel_policy
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rz_section_nodes
from lmesim.materials.presets import p265gh_convection_test
from lmesim.materials.state import ConstitutiveUpdate
from lmesim.physics.thermomechanics import CoupledBody
from lmesim.solvers import newton as newton_module
from lmesim.solvers.constraints import Constraints, TiedGroup
from lmesim.solvers.linear import checked_solve, direct_solver, pardiso_available
from lmesim.solvers.reduction import ReducedFactor, ReducedTangent


def _best(f, repeat):
    """(best wall s, best CPU s, last result)."""
    walls, cpus, out = [], [], None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = f()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return min(walls), min(cpus), out


def _timed(r: dict, key: str, f, repeat: int):
    """Time f into r[key] = (wall, CPU); return its result."""
    wall, cpu, out = _best(f, repeat)
    r[key] = (wall, cpu)
    return out


def _problem(target: float):
    with kernel_policy("numba"):  # as the coupled analysis prepares (analyses/common.py)
        return _build(target)


def _build(target: float):
    nodes_wanted = target / 3.0
    nz = int(round(np.sqrt(nodes_wanted * 3.0)))
    nr = max(2, int(round(nodes_wanted / nz)) - 1)
    disc = Discretization.build(rz_section_nodes(0.0, 0.01, 0.0, 0.03, [nr, nz - 1], 0.0, 0), kind="axisymmetric",
                                points_per_simplex=1)
    bb = BodyBasis.build(disc, 1.8)
    update = ConstitutiveUpdate(p265gh_convection_test())
    store = FieldStore(disc.points.count)
    update.init_state(store, 293.15)
    body = CoupledBody(bb, update, conduction=True)
    X = body.reference
    u = np.column_stack([-0.0025 * X[:, 0], 0.005 * X[:, 1]])  # 0.5 % axial strain: plastic
    z = body.join(u, np.full(disc.n_nodes, 300.0))
    c = Constraints(body.size)
    bottom = X[:, 1] == 0.0
    c.fix(body.u_dofs[bottom, 1], 0.0)
    c.fix(body.T_dofs[bottom], 293.15)
    top = np.isclose(X[:, 1], X[:, 1].max())
    c.tie(TiedGroup("platen", body.u_dofs[top, 1], force=lambda t: -1e3))
    return body, store, z, c


def run(target: float, repeat: int) -> dict:
    body, store, z, constraints = _problem(target)
    update = body.update
    dt = 0.1
    T = constraints.matrix()
    Tt = T.T.tocsr()
    F, Tp, gT = body.point_fields(z)
    assert body.pattern.compiled  # the numba scatters, as in a coupled run
    r = {"unknowns": body.size, "reduced": T.shape[1], "points": body.bb.sf.n_points, "nnz_full": body.pattern.nnz}
    r["update"] = _best(lambda: update.evaluate(store, F, Tp, dt, gT), repeat)[:2]
    terms = _timed(r, "evaluation", lambda: body.evaluate(store, z, dt, tangent=False), repeat)
    data = _timed(r, "assembly", lambda: body.tangent_data(terms), repeat)
    rhs = -(Tt @ terms.residual)
    solver = direct_solver(T.shape[1], symmetric=True, definite=False)
    r["solver"] = solver.name

    # -- old path: scipy products, pypardiso factorisation (analysis every time) ----------------
    def old_reduce():
        k = body.pattern.matrix(data)
        kq = (Tt @ k @ T).tocsc()
        d = np.abs(kq.diagonal())
        s = 1.0 / np.sqrt(np.where(d > 0.0, d, 1.0))
        S = sp.diags(s)
        return s, (S @ kq @ S).tocsc()

    (s_old, scaled) = _timed(r, "old_reduction", old_reduce, repeat)
    lu = _timed(r, "old_factorisation", lambda: solver.factorize(scaled), repeat)
    x_old = _timed(r, "old_solve", lambda: s_old * checked_solve(lu, scaled, s_old * rhs, "bench", tol=1e-6), repeat)
    # the whole old step as newton runs it (reduction products and _scaled_solve)
    kq_old = (Tt @ body.pattern.matrix(data) @ T).tocsc()
    r["old_scaled_solve"] = _best(lambda: newton_module._scaled_solve(solver, kq_old, rhs, "bench"), repeat)[:2]

    # -- new path ------------------------------------------------------------------------------
    pardiso = pardiso_available() and solver.name == "pardiso"
    backend = "pardiso" if pardiso else "superlu"
    w, c = time.perf_counter(), time.process_time()
    rt = ReducedTangent(body.pattern.indptr, body.pattern.indices, body.size, T, symmetric=True, solver=backend)
    r["map_build"] = (time.perf_counter() - w, time.process_time() - c)
    w, c = time.perf_counter(), time.process_time()
    first = rt.factorize(data)  # the analysis (phase 11) is made here
    r["analysis_and_first_factorisation"] = (time.perf_counter() - w, time.process_time() - c)
    del first
    (values, scale) = _timed(r, "new_reduction", lambda: rt.scaled_values(data), repeat)
    factor = _timed(r, "new_factorisation", lambda: ReducedFactor(rt, values, scale), repeat)
    x_new = _timed(r, "new_solve", lambda: factor.solve(rhs, "bench"), repeat)
    r["agreement"] = float(np.abs(x_new - x_old).max() / np.abs(x_old).max())
    r["backend"] = backend
    if pardiso:
        r["factor_nnz"], r["factor_mflop"] = rt._handle.iparm(18), rt._handle.iparm(19)
        for ordering in (0, 2, 3):
            rto = ReducedTangent(body.pattern.indptr, body.pattern.indices, body.size, T, symmetric=True,
                                 solver="pardiso", ordering=ordering)
            w, c = time.perf_counter(), time.process_time()
            rto.factorize(data)
            r[f"ordering{ordering}_first"] = (time.perf_counter() - w, time.process_time() - c)
            r[f"ordering{ordering}_factorisation"] = _best(lambda rto=rto: ReducedFactor(rto, values, scale),
                                                           repeat)[:2]
            r[f"ordering{ordering}_mflop"] = rto._handle.iparm(19)
            del rto
        single = ReducedTangent(body.pattern.indptr, body.pattern.indices, body.size, T, symmetric=True,
                                solver="pardiso", single=True)
        single.factorize(data)
        sf = _timed(r, "single_factorisation", lambda: ReducedFactor(single, values, scale), repeat)
        x_single = _timed(r, "single_solve", lambda: sf.solve(rhs, "bench"), repeat)
        r["single_agreement"] = float(np.abs(x_single - x_old).max() / np.abs(x_old).max())
    parts_old = ("evaluation", "assembly", "old_reduction", "old_factorisation", "old_solve")
    parts_new = ("evaluation", "assembly", "new_reduction", "new_factorisation", "new_solve")
    r["old_iteration"] = tuple(sum(r[p][i] for p in parts_old) for i in range(2))
    r["new_iteration"] = tuple(sum(r[p][i] for p in parts_new) for i in range(2))
    if pardiso:
        parts_single = ("evaluation", "assembly", "new_reduction", "single_factorisation", "single_solve")
        r["single_iteration"] = tuple(sum(r[p][i] for p in parts_single) for i in range(2))
    return r


def _machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{model}, {os.cpu_count()} cores, load {load:.1f}, NUMBA_NUM_THREADS="
            f"{os.environ.get('NUMBA_NUM_THREADS', 'all')}, MKL_NUM_THREADS={os.environ.get('MKL_NUM_THREADS', 'all')}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="*", type=float, default=[1e4])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(f"# {_machine()}")
    for size in args.sizes:
        r = run(size, args.repeat)
        print(f"\n## {r['unknowns']} dofs, {r['reduced']} reduced unknowns, {r['points']} points, "
              f"{r['nnz_full']} pattern entries; direct solver {r['solver']}, new path on {r['backend']}")
        print("| part | wall s | CPU s |\n|---|---|---|")
        for key, value in r.items():
            if isinstance(value, tuple):
                print(f"| {key} | {value[0]:.4f} | {value[1]:.4f} |")
        for key in ("factor_nnz", "factor_mflop", "ordering0_mflop", "ordering2_mflop", "ordering3_mflop",
                    "agreement", "single_agreement"):
            if key in r:
                print(f"{key}: {r[key]:.3g}")
        print(flush=True)


if __name__ == "__main__":
    main()
