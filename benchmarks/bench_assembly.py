"""Assembly and solve times: conduction (scalar) and elasticity (2 dofs/node), 2D.

Run: ``.venv/bin/python benchmarks/bench_assembly.py [--max-points 1000000]``.
Serial assembly kernels (numba); scipy SuperLU for the solve.
"""

import argparse
import platform
import time

import numpy as np

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes
from lmesim.physics.conduction import conductivity_matrix
from lmesim.physics.elasticity import stiffness_matrix
from lmesim.solvers.system import DirichletSystem


def bench(target_points: int) -> dict:
    n = max(2, int(round(np.sqrt(target_points / 6))))
    disc = Discretization.build(rectangle_nodes([0, 0], [1, 1], [n, n], 0.2, 1))
    t0 = time.perf_counter()
    bb = BodyBasis.build(disc, 1.8)
    t1 = time.perf_counter()
    p1 = SparsityPattern(bb.sf, 1)
    t2 = time.perf_counter()
    conductivity_matrix(bb, p1, np.full(disc.points.count, 46.0))  # warm
    t3 = time.perf_counter()
    k = conductivity_matrix(bb, p1, np.full(disc.points.count, 46.0))
    t4 = time.perf_counter()
    fixed = np.zeros(disc.n_nodes, dtype=bool)
    fixed[disc.nodes[:, 0] < 1e-12] = True
    sys_ = DirichletSystem(k, fixed)
    sys_.solve(np.ones(disc.n_nodes), np.zeros(fixed.sum()))
    t5 = time.perf_counter()
    p2 = SparsityPattern(bb.sf, 2)
    t6 = time.perf_counter()
    ke = stiffness_matrix(bb, p2, 200e9, 0.3)
    t7 = time.perf_counter()
    fixed2 = np.repeat(fixed, 2)
    solve2 = float("nan")
    if disc.points.count <= 200_000:  # SuperLU fill-in makes the 1e6 elastic solve impractical here
        DirichletSystem(ke, fixed2).solve(np.ones(2 * disc.n_nodes), np.zeros(fixed2.sum()))
        solve2 = time.perf_counter() - t7
    return dict(points=disc.points.count, nodes=disc.n_nodes, basis=t1 - t0, pattern1=t2 - t1,
                assemble1=t4 - t3, solve1=t5 - t4, nnz1=p1.nnz, pattern2=t6 - t5, assemble2=t7 - t6,
                solve2=solve2, nnz2=p2.nnz, neighbours=float(bb.sf.neighbour_counts().mean()))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-points", type=int, default=1_000_000)
    args = ap.parse_args()
    print(f"# {platform.machine()} {platform.processor()}, Python {platform.python_version()}")
    print("| material points | nodes | neighbours | basis+correction [s] | thermal: pattern / assembly / "
          "solve [s] (nnz) | elastic: pattern / assembly / solve [s] (nnz) |")
    print("|---|---|---|---|---|---|")
    for size in (10_000, 100_000, 1_000_000):
        if size > args.max_points:
            continue
        r = bench(size)
        print(f"| {r['points']:,} | {r['nodes']:,} | {r['neighbours']:.1f} | {r['basis']:.2f} | "
              f"{r['pattern1']:.2f} / {r['assemble1']:.2f} / {r['solve1']:.2f} ({r['nnz1']:,}) | "
              f"{r['pattern2']:.2f} / {r['assemble2']:.2f} / {r['solve2']:.2f} ({r['nnz2']:,}) |", flush=True)


if __name__ == "__main__":
    main()
