"""Basis build time with each gradient correction (none, test side, symmetric), 2D.

Run: ``.venv/bin/python benchmarks/bench_corrections.py``. Unit square perturbed by 0.2
spacing, Delaunay, 3 material points per triangle, gamma 1.8; best of 2 after a warm-up.
"""

import os
import platform
import time

import numba
import numpy as np

from lmesim.basis.body import BodyBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, numba threads {numba.get_num_threads()}")
    print("| material points | nodes | none [s] | test side [s] | symmetric [s] |")
    print("|---|---|---|---|---|")
    warm = Discretization.build(rectangle_nodes([0, 0], [1, 1], [8, 8], 0.2, 1))
    for corr in (False, True, "symmetric"):
        BodyBasis.build(warm, 1.8, correction=corr)
    for target in (10_000, 100_000):
        n = int(np.sqrt(target / 6))
        disc = Discretization.build(rectangle_nodes([0, 0], [1, 1], [n, n], 0.2, 1))
        times = []
        for corr in (False, True, "symmetric"):
            best = np.inf
            for _ in range(2):
                t0 = time.perf_counter()
                BodyBasis.build(disc, 1.8, correction=corr)
                best = min(best, time.perf_counter() - t0)
            times.append(best)
        print(f"| {disc.points.count:,} | {disc.n_nodes:,} | " + " | ".join(f"{t:.2f}" for t in times) + " |")


if __name__ == "__main__":
    main()
