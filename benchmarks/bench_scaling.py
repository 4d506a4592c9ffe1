"""Scaling table of the core (issue 9): basis, pattern, assembly and solve, 1e4 to 1e6 points, before and after.

Run: ``.venv/bin/python benchmarks/bench_scaling.py [--sizes 10000 100000 1000000] [--repeat 3]
[--skip-before-solve-above 200000]``.

2D thermal conduction on the unit square, nodes of a grid perturbed by 0.2 spacing,
Delaunay, 3 material points per triangle, gamma 1.8, lmesim's default support TOL (1e-6 from
version 0.2.0, about 11 neighbours; the tables of docs/performance.md were measured at 1e-10,
about 20), symmetric gradient correction for the matrix. Every part is timed in one
process, "before" and "after" on the same points, back to back:

==========  ==========================================  ===========================================
part        before (kept in the tree as references)     after (the code a run uses)
==========  ==========================================  ===========================================
basis       scipy KD-tree search (k = 32, numpy          numba cell-list search and the lean
            post-processing, ``find_neighbours_kdtree``)  kernels (``LMEBasis.evaluate``)
            + ``basis/kernels_reference.py``
pattern     scipy ``N^T N`` of the point-node adjacency   ``SparsityPattern`` (numba node graph,
            (sorted CSR), as the previous release         with the node -> point adjacency)
assembly    ``assembly/reference.py`` (serial, binary     ``conductivity_matrix`` (O(1) scatter,
            search of each entry, d x d tensor)           isotropic form, row-parallel)
solve       SuperLU (``DirectSolver``), setup + solve     ``make_solver("auto", n)``, setup + solve
==========  ==========================================  ===========================================

The solve is the steady problem ``K T = 1`` with T = 0 on x = 0 through
``ConstrainedSystem``. Times are wall seconds, best of ``--repeat`` (one run at sizes
above 2e5, where a part takes seconds); the exponent is the slope of ``np.polyfit`` on
log(time) against log(points) over the sizes measured. The SuperLU solve is skipped above
``--skip-before-solve-above`` points (its 1e6 factorisation took 68-320 s and 2.9 GB,
docs/performance.md). Numba threads as set by ``NUMBA_NUM_THREADS`` (default: all cores).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numba
import numpy as np
import scipy.sparse as sp

from lmesim.assembly.pattern import SparsityPattern, assemble_scalar_form
from lmesim.basis.body import BodyBasis
from lmesim.basis.kernels_reference import lme_evaluate_reference
from lmesim.basis.lme import LMEBasis
from lmesim.basis.neighbours import find_neighbours_kdtree, support_radius
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import grid_nodes
from lmesim.physics.conduction import conductivity_matrix
from lmesim.solvers.constraints import Constraints
from lmesim.solvers.linear import DirectSolver, make_solver
from lmesim.solvers.system import ConstrainedSystem

CONDUCTIVITY = 46.0  # W/(m K)


def _best(fn, repeat: int):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _basis_before(basis: LMEBasis, x, h, required):
    radius = support_radius(h, basis.gamma, basis.support_tol)
    off, idx = find_neighbours_kdtree(basis.nodes, x, radius, required)
    return lme_evaluate_reference(x, h, np.full(len(h), basis.gamma), basis.nodes, off, idx, np.zeros_like(x),
                                  basis.newton_tol, basis.max_iter)


def _pattern_before(sf) -> sp.csr_matrix:
    """The previous release's pattern: the node graph as ``N^T N`` of the point-node adjacency."""
    n = sp.csr_matrix((np.ones(sf.indices.size), sf.indices, sf.offsets), shape=(sf.n_points, sf.n_nodes))
    g = (n.T @ n).tocsr()
    g.sort_indices()
    return g


def _solve(k: sp.csr_matrix, fixed: np.ndarray, solver) -> float:
    c = Constraints(k.shape[0])
    c.fix(fixed, 0.0)
    t0 = time.perf_counter()
    ConstrainedSystem(k, c, "scaling benchmark", solver=solver).solve(np.ones(k.shape[0]))
    return time.perf_counter() - t0


def run(size: int, repeat: int, skip_before_solve: int) -> dict:
    n = max(2, int(round(np.sqrt(size / 6))))
    nodes = grid_nodes([0.0, 0.0], [1.0, 1.0], [n, n], 0.2, 1)
    disc = Discretization.build(nodes, points_per_simplex=3)
    mp = disc.points
    x, h, required = mp.x, mp.h, disc.simplices[mp.simplex]
    m = len(h)
    rep = repeat if m <= 200_000 else 1
    basis = LMEBasis(nodes, 1.8)
    basis.evaluate(x[:10], h[:10], required=required[:10])  # JIT cache loading, not timed
    _basis_before(basis, x[:10], h[:10], required[:10])
    row = {"points": m, "nodes": len(nodes)}
    row["basis_before"], _ = _best(lambda: _basis_before(basis, x, h, required), rep)
    row["basis_after"], _ = _best(lambda: basis.evaluate(x, h, required=required), rep)
    bb = BodyBasis.build(disc, 1.8)  # with the symmetric correction: the matrix of a run
    sf = bb.sf
    row["neighbours"] = float(sf.neighbour_counts().mean())
    SparsityPattern(sf, 1)
    row["pattern_before"], _ = _best(lambda: _pattern_before(sf), rep)
    row["pattern_after"], pattern = _best(lambda: SparsityPattern(sf, 1), rep)
    k_points = np.full(m, CONDUCTIVITY)
    coef = np.ascontiguousarray((mp.weight * CONDUCTIVITY)[:, None, None] * np.eye(2))
    args = (pattern.indptr, pattern.indices, sf.offsets, sf.indices, bb.test_grads, sf.grads, coef)
    assemble_scalar_form(pattern.indptr, pattern.indices, sf.offsets[:2], sf.indices, bb.test_grads, sf.grads,
                         coef)  # cache loading
    row["assembly_before"], data = _best(lambda: assemble_scalar_form(*args), rep)
    conductivity_matrix(bb, pattern, k_points)
    row["assembly_after"], k = _best(lambda: conductivity_matrix(bb, pattern, k_points), rep)
    assert np.allclose(k.data, data, rtol=1e-10, atol=1e-12 * np.abs(data).max()), "assembly mismatch"
    row["nnz"] = k.nnz
    fixed = disc.nodes[:, 0] < 1e-12
    unknowns = int((~fixed).sum())
    auto = make_solver("auto", unknowns)
    row["solver_after"] = getattr(auto, "name", type(auto).__name__)
    row["solve_before"] = (_solve(k, fixed, DirectSolver()) if m <= skip_before_solve else float("nan"))
    row["solve_after"] = _solve(k, fixed, lambda nq: make_solver("auto", nq))
    return row


def _exponent(sizes, times) -> float:
    ok = [(s, t) for s, t in zip(sizes, times, strict=True) if np.isfinite(t)]
    if len(ok) < 2:
        return float("nan")
    s, t = np.array(ok).T
    return float(np.polyfit(np.log(s), np.log(t), 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-before-solve-above", type=int, default=200_000)
    args = ap.parse_args()
    started = time.perf_counter()
    load0 = os.getloadavg()
    rows = []
    for size in args.sizes:
        rows.append(run(size, args.repeat, args.skip_before_solve_above))
        r = rows[-1]
        print(f"# {r['points']:,} points done after {time.perf_counter() - started:.0f} s", flush=True)
    load1 = os.getloadavg()
    print(f"# {platform.machine()} {platform.processor()}, {os.cpu_count()} cores, numba {numba.__version__} "
          f"({numba.get_num_threads()} threads), Python {platform.python_version()}; load average before "
          f"{load0[0]:.2f} / after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; total "
          f"{time.perf_counter() - started:.0f} s")
    parts = ("basis", "pattern", "assembly", "solve")
    print("| material points | nodes | neighbours | nnz | " + " | ".join(
        f"{p} before [s] | {p} after [s]" for p in parts) + " | auto solver |")
    print("|---" * (5 + 2 * len(parts)) + "|")
    for r in rows:
        cells = " | ".join(f"{r[p + '_before']:.3f} | {r[p + '_after']:.3f}" for p in parts).replace("nan", "skipped")
        print(f"| {r['points']:,} | {r['nodes']:,} | {r['neighbours']:.1f} | {r['nnz']:,} | {cells} | "
              f"{r['solver_after']} |")
    sizes = [r["points"] for r in rows]
    fits = " | ".join(f"{_exponent(sizes, [r[p + '_before'] for r in rows]):.2f} | "
                      f"{_exponent(sizes, [r[p + '_after'] for r in rows]):.2f}" for p in parts)
    print(f"| exponent | | | | {fits} | |")


if __name__ == "__main__":
    main()
