"""Time per Newton iteration of the coupled solver, split into its parts (docs/performance.md).

A P265GH cylinder (axisymmetric, conduction on, quasi-static) strained into plasticity, at
about 1e4 and 1e5 unknowns (u_r, u_z, T per node). One iteration is: the constitutive update
at every material point, the residual (internal forces and thermal residual), the tangent
(u-u, u-T, T-T blocks into the pattern, plus the constraint reduction), and the linear solve
of the symmetric indefinite tangent: "direct" (MKL PARDISO, symmetric indefinite, where it is
installed and the system has at least 2,500 unknowns; SuperLU otherwise), with SuperLU's
factorisation timed beside it (an AMG-Krylov solve needs a definite matrix).
Run: ``python benchmarks/bench_coupled.py [--sizes 1e4 1e5]``.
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
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rz_section_nodes
from lmesim.materials.presets import p265gh_convection_test
from lmesim.materials.state import ConstitutiveUpdate
from lmesim.physics.thermomechanics import CoupledBody
from lmesim.solvers.linear import DirectSolver, PardisoSolver, checked_solve, direct_solver, pardiso_available


def _best(f, repeat=3):
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


def run(target: float) -> dict[str, float]:
    nodes_wanted = target / 3.0
    nz = int(round(np.sqrt(nodes_wanted * 3.0)))
    nr = max(2, int(round(nodes_wanted / nz)) - 1)
    disc = Discretization.build(rz_section_nodes(0.0, 0.01, 0.0, 0.03, [nr, nz - 1], 0.0, 0), kind="axisymmetric",
                                points_per_simplex=1)
    t0 = time.perf_counter()
    bb = BodyBasis.build(disc, 1.8)
    t_basis = time.perf_counter() - t0
    update = ConstitutiveUpdate(p265gh_convection_test())
    store = FieldStore(disc.points.count)
    update.init_state(store, 293.15)
    t0 = time.perf_counter()
    body = CoupledBody(bb, update, conduction=True)
    t_pattern = time.perf_counter() - t0
    X = body.reference
    u = np.column_stack([-0.0025 * X[:, 0], 0.005 * X[:, 1]])  # 0.5 % axial strain: plastic
    z = body.join(u, np.full(disc.n_nodes, 300.0))
    dt = 0.1
    F, Tp, gT = body.point_fields(z)
    t_update, res = _best(lambda: update.evaluate(store, F, Tp, dt, gT))
    assert res.dp.max() > 0
    t_eval, terms = _best(lambda: body.evaluate(store, z, dt, tangent=False))
    t_tangent, data = _best(lambda: body.tangent_data(terms))
    k = body.pattern.matrix(data)
    fixed = np.zeros(body.size, dtype=bool)
    fixed[body.u_dofs[X[:, 1] == 0.0, 1]] = True  # hold z = 0 axially
    fixed[body.T_dofs[X[:, 1] == 0.0]] = True
    free = np.flatnonzero(~fixed)
    t_reduce, kq = _best(lambda: k[free][:, free].tocsc())
    scale = 1.0 / np.sqrt(np.abs(kq.diagonal()))  # the Newton solve's symmetric scaling (solvers/newton.py)
    ks = (sp.diags(scale) @ kq @ sp.diags(scale)).tocsc()
    solver = direct_solver(ks.shape[0], symmetric=True, definite=False)
    t_factor, lu = _best(lambda: solver.factorize(ks), repeat=2)
    # both direct solvers on the same matrix, whichever "direct" picked (the crossover of PARDISO_MIN_UNKNOWNS)
    t_superlu, slu = (_best(lambda: DirectSolver().factorize(ks), repeat=2) if solver.name != "superlu"
                      else (t_factor, lu))
    t_pardiso = float("nan")
    if pardiso_available():
        t_pardiso, _ = (_best(lambda: PardisoSolver(True, False).factorize(ks), repeat=2) if solver.name != "pardiso"
                        else (t_factor, 0))
    rhs = -terms.residual[free] * scale
    t_solve, _ = _best(lambda: checked_solve(lu, ks, rhs, "bench"))
    t_superlu_solve, _ = _best(lambda: checked_solve(slu, ks, rhs, "bench"))
    return {"unknowns": body.size, "points": disc.points.count, "basis_s": t_basis, "pattern_s": t_pattern,
            "update_s": t_update, "residual_s": t_eval - t_update, "tangent_s": t_tangent + t_reduce,
            "factor_s": t_factor, "solve_s": t_solve, "solver": solver.name, "superlu_factor_s": t_superlu,
            "pardiso_factor_s": t_pardiso, "superlu_solve_s": t_superlu_solve,
            "iteration_s": t_eval + t_tangent + t_reduce + t_factor + t_solve}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="*", type=float, default=[1e4, 1e5])
    args = parser.parse_args()
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'all')}")
    print("| unknowns | points | update s | residual s | tangent s | solver | factorise s | solve s | iteration s "
          "| SuperLU factorise s | PARDISO factorise s | SuperLU solve s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for size in args.sizes:
        r = run(size)
        print(f"| {r['unknowns']} | {r['points']} | {r['update_s']:.3f} | {r['residual_s']:.3f} | "
              f"{r['tangent_s']:.3f} | {r['solver']} | {r['factor_s']:.3f} | {r['solve_s']:.3f} | "
              f"{r['iteration_s']:.3f} | {r['superlu_factor_s']:.3f} | {r['pardiso_factor_s']:.3f} | "
              f"{r['superlu_solve_s']:.3f} |",
              flush=True)


if __name__ == "__main__":
    main()
