"""Basis evaluation throughput: material points per second per core (2D and 3D).

Run: ``.venv/bin/python benchmarks/bench_basis.py [--max-points 1000000]``.
Single-threaded (NUMBA_NUM_THREADS=1) so the figure is per core; the neighbour
search (scipy KD-tree) is timed apart from the LME Newton solve.
"""

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

from lmesim.basis.lme import LMEBasis  # noqa: E402
from lmesim.geometry.discretization import Discretization  # noqa: E402
from lmesim.geometry.nodesets import grid_nodes  # noqa: E402


def bench(dim: int, target_points: int, gamma: float) -> dict:
    per_simplex = 3 if dim == 2 else 4
    simplices_per_cell = 2 if dim == 2 else 6
    cells = target_points / (per_simplex * simplices_per_cell)
    n = max(2, int(round(cells ** (1.0 / dim))))
    nodes = grid_nodes([0.0] * dim, [1.0] * dim, [n] * dim, 0.2, 1)
    disc = Discretization.build(nodes, points_per_simplex=per_simplex)
    mp = disc.points
    basis = LMEBasis(nodes, gamma)
    required = disc.simplices[mp.simplex]
    basis.evaluate(mp.x[:10], mp.h[:10], required=required[:10])  # compile / load cache
    t0 = time.perf_counter()
    nbr = basis.neighbourhoods(mp.x, mp.h, required)
    t1 = time.perf_counter()
    sf = basis.evaluate(mp.x, mp.h, required=required, neighbours=nbr)
    t2 = time.perf_counter()
    warm = basis.evaluate(mp.x, mp.h, neighbours=nbr, lam0=sf.lam)
    t3 = time.perf_counter()
    return dict(dim=dim, gamma=gamma, points=mp.count, nodes=len(nodes),
                neighbours=float(sf.neighbour_counts().mean()), iterations=float(sf.iterations.mean()),
                search_s=t1 - t0, lme_s=t2 - t1, lme_warm_s=t3 - t2,
                lme_rate=mp.count / (t2 - t1), total_rate=mp.count / (t2 - t0),
                warm_rate=mp.count / (t3 - t2), warm_iterations=float(warm.iterations.mean()))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-points", type=int, default=1_000_000)
    args = ap.parse_args()
    print(f"# {platform.machine()} {platform.processor()}, Python {platform.python_version()}, "
          f"NUMBA_NUM_THREADS={os.environ['NUMBA_NUM_THREADS']}")
    print("| dim | gamma | material points | nodes | mean neighbours | Newton its | KD search [s] | "
          "LME [s] | LME pts/s | search+LME pts/s | warm-start pts/s (its) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for dim in (2, 3):
        for size in (10_000, 100_000, 1_000_000):
            if size > args.max_points:
                continue
            for gamma in (1.8,) if size != 100_000 else (1.8, 4.0):
                r = bench(dim, size, gamma)
                print(f"| {r['dim']}D | {r['gamma']} | {r['points']:,} | {r['nodes']:,} | {r['neighbours']:.1f} | "
                      f"{r['iterations']:.1f} | {r['search_s']:.2f} | {r['lme_s']:.2f} | {r['lme_rate']:,.0f} | "
                      f"{r['total_rate']:,.0f} | {r['warm_rate']:,.0f} ({r['warm_iterations']:.1f}) |", flush=True)


if __name__ == "__main__":
    main()
