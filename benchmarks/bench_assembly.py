"""Pattern, assembly (and optionally solve) times: conduction (scalar) and elasticity (2 dofs/node), 2D.

Run: ``.venv/bin/python benchmarks/bench_assembly.py [--max-points 1000000] [--threads 1 2] [--solve]``.
For each size the basis is built once; then, for each thread count (``numba.set_num_threads``),
the best of ``--repeat`` runs of the thermal and elastic pattern construction and assembly
(after a warm-up call, so JIT compilation and cache loading are not timed), with the best
process CPU time of the assembly (all threads; on a shared machine it shows the work when
the wall time is inflated by other processes). ``memory`` is
what the pattern object holds in numpy arrays (its CSR arrays included), in MB. The
solve (scipy SuperLU of the Dirichlet-reduced system) is optional and run once.
"""

import argparse
import logging
import os
import platform
import time

import numba
import numpy as np

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes
from lmesim.physics.conduction import conductivity_matrix
from lmesim.physics.elasticity import stiffness_matrix
from lmesim.solvers.system import DirichletSystem

log = logging.getLogger("bench_assembly")


def _best(fn, repeat: int) -> tuple[float, float, object]:
    """Best wall time, best process CPU time (all threads) and the result of ``repeat`` calls."""
    best, cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return best, cpu, out


def _memory_mb(pattern: SparsityPattern) -> float:
    return sum(v.nbytes for v in vars(pattern).values() if isinstance(v, np.ndarray)) / 1e6


def bench(bb: BodyBasis, threads: int, repeat: int, solve: bool) -> dict:
    numba.set_num_threads(threads)
    disc = bb.disc
    k_th = np.full(disc.points.count, 46.0)
    SparsityPattern(bb.sf, 1)  # warm: JIT / cache loading
    t_p1, _, p1 = _best(lambda: SparsityPattern(bb.sf, 1), repeat)
    conductivity_matrix(bb, p1, k_th)
    t_a1, c_a1, k = _best(lambda: conductivity_matrix(bb, p1, k_th), repeat)
    t_p2, _, p2 = _best(lambda: SparsityPattern(bb.sf, 2), repeat)
    stiffness_matrix(bb, p2, 200e9, 0.3)
    t_a2, c_a2, ke = _best(lambda: stiffness_matrix(bb, p2, 200e9, 0.3), repeat)
    s1 = s2 = float("nan")
    if solve:
        fixed = disc.nodes[:, 0] < 1e-12
        t0 = time.perf_counter()
        DirichletSystem(k, fixed).solve(np.ones(disc.n_nodes), np.zeros(fixed.sum()))
        s1 = time.perf_counter() - t0
        if disc.points.count <= 200_000:  # SuperLU fill-in makes the 1e6 elastic solve impractical
            fixed2 = np.repeat(fixed, 2)
            t0 = time.perf_counter()
            DirichletSystem(ke, fixed2).solve(np.ones(2 * disc.n_nodes), np.zeros(fixed2.sum()))
            s2 = time.perf_counter() - t0
    return dict(pattern1=t_p1, assemble1=t_a1, cpu1=c_a1, nnz1=p1.nnz, mem1=_memory_mb(p1), solve1=s1,
                pattern2=t_p2, assemble2=t_a2, cpu2=c_a2, nnz2=p2.nnz, mem2=_memory_mb(p2), solve2=s2)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-points", type=int, default=1_000_000)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--solve", action="store_true", help="also time the SuperLU solves (once)")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    log.info("# %s %s, %d cpus, Python %s, numba %s", platform.machine(), platform.processor(), os.cpu_count(),
             platform.python_version(), numba.__version__)
    log.info("| material points | nodes | neighbours | threads | basis [s] | thermal: pattern / assembly "
             "(CPU) [s] (nnz, MB) | elastic: pattern / assembly (CPU) [s] (nnz, MB) | solve thermal / elastic [s] |")
    log.info("|---|---|---|---|---|---|---|---|")
    for size in args.sizes:
        if size > args.max_points:
            continue
        n = max(2, int(round(np.sqrt(size / 6))))
        disc = Discretization.build(rectangle_nodes([0, 0], [1, 1], [n, n], 0.2, 1))
        t0 = time.perf_counter()
        bb = BodyBasis.build(disc, 1.8)
        t_basis = time.perf_counter() - t0
        for threads in args.threads:
            r = bench(bb, threads, args.repeat, args.solve)
            log.info("| %s | %s | %.1f | %d | %.2f | %.3f / %.3f (%.3f) (%s, %.0f) | %.3f / %.3f (%.3f) (%s, %.0f) "
                     "| %.2f / %.2f |", f"{disc.points.count:,}", f"{disc.n_nodes:,}",
                     float(bb.sf.neighbour_counts().mean()), threads, t_basis, r["pattern1"], r["assemble1"],
                     r["cpu1"], f"{r['nnz1']:,}", r["mem1"], r["pattern2"], r["assemble2"], r["cpu2"],
                     f"{r['nnz2']:,}", r["mem2"], r["solve1"], r["solve2"])
        del bb, disc


if __name__ == "__main__":
    main()
