"""Linear solvers: SuperLU against pyamg smoothed aggregation + CG, thermal and elastic, 2D.

Run: ``.venv/bin/python benchmarks/bench_solvers.py [--sizes 10000 100000 1000000]
[--physics thermal elastic] [--solvers superlu amg] [--repeat 3]``.

Problems: the unit square, nodes on a grid perturbed by 0.2 spacing, Delaunay, 3 material
points per triangle, gamma 1.8, symmetric gradient correction; conductivity 46 W/(m K) or
E = 200 GPa, nu = 0.3 (plane strain); the nodes on x = 0 fixed (temperature, or both
displacement components), a uniform nodal load of 1. The assembled matrices are cached
in ``--cache`` (default ``/tmp/lmesim_bench_solvers``) with ``scipy.sparse.save_npz``,
because building the 1e6-point basis and stiffness takes minutes; delete the folder to
rebuild them.

For each solver: setup (SuperLU factorisation, or the AMG hierarchy), solve (one
right-hand side, through :func:`~lmesim.solvers.linear.checked_solve`), the peak resident
memory above the memory before the setup (Linux ``VmHWM`` after resetting it through
``/proc/self/clear_refs``; ``ru_maxrss`` elsewhere, an upper bound), the relative
residual ``|A x - b|_inf / (|A|_inf |x|_inf + |b|_inf)`` and, for AMG, the CG iterations.
Best of ``--repeat`` runs (1 for a run over 30 s, unless ``--repeat`` is above 3). SuperLU is skipped above
``--direct-max-unknowns`` (its fill would not fit the machine: the 1e6 elastic system).
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from lmesim.solvers.constraints import Constraints
from lmesim.solvers.elastic import rigid_modes
from lmesim.solvers.linear import AMGSolver, DirectSolver, checked_solve, make_solver
from lmesim.solvers.system import reduced_modes


def _matrices(points: int, cache: Path) -> tuple[np.ndarray, sp.csr_matrix, sp.csr_matrix, float]:
    """(nodes (n, 2) m, K thermal (n, n) W/K, K elastic (2n, 2n) N/m, build time s) for about ``points``."""
    n = max(2, int(round(np.sqrt(points / 6))))
    files = [cache / f"{name}_{n}.npz" for name in ("nodes", "thermal", "elastic")]
    if all(f.exists() for f in files):
        return np.load(files[0])["nodes"], sp.load_npz(files[1]).tocsr(), sp.load_npz(files[2]).tocsr(), float("nan")
    from lmesim.assembly.pattern import SparsityPattern
    from lmesim.basis.body import BodyBasis
    from lmesim.geometry.discretization import Discretization
    from lmesim.geometry.nodesets import rectangle_nodes
    from lmesim.physics.conduction import conductivity_matrix
    from lmesim.physics.elasticity import stiffness_matrix

    t0 = time.perf_counter()
    disc = Discretization.build(rectangle_nodes([0, 0], [1, 1], [n, n], 0.2, 1))
    bb = BodyBasis.build(disc, 1.8)
    k = conductivity_matrix(bb, SparsityPattern(bb.sf, 1), np.full(disc.points.count, 46.0))
    ke = stiffness_matrix(bb, SparsityPattern(bb.sf, 2), 200e9, 0.3)
    build = time.perf_counter() - t0
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(files[0], nodes=disc.nodes, points=disc.points.count)
    sp.save_npz(files[1], k, compressed=False)
    sp.save_npz(files[2], ke, compressed=False)
    return disc.nodes, k, ke, build


def _points(cache: Path, n: int) -> int:
    return int(np.load(cache / f"nodes_{n}.npz")["points"])


def _rss_kib(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise KeyError(field)


def _reset_peak() -> int:
    """Reset the peak RSS and return the current RSS (KiB); -1 where /proc cannot do it."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return _rss_kib("VmRSS")
    except OSError:
        return -1


def _peak_since(base: int) -> float:
    """Peak RSS above ``base`` (GiB)."""
    if base >= 0:
        return (_rss_kib("VmHWM") - base) / 2**20
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def _run(solver, reduced: sp.csr_matrix, b: np.ndarray, near_null) -> dict:
    base = _reset_peak()
    t0 = time.perf_counter()
    factor = solver.factorize(reduced, near_null=near_null) if near_null is not None else solver.factorize(reduced)
    t1 = time.perf_counter()
    x = checked_solve(factor, reduced, b, "benchmark")
    t2 = time.perf_counter()
    a_norm = float(abs(reduced).sum(axis=1).max())
    res = float(np.abs(reduced @ x - b).max()) / (a_norm * float(np.abs(x).max()) + float(np.abs(b).max()))
    out = dict(setup=t1 - t0, solve=t2 - t1, peak=_peak_since(base), residual=res,
               its=getattr(factor, "iterations", None), x=x)
    del factor
    return out


def bench(points: int, cache: Path, repeat: int, direct_max: int, physics_names: list[str],
          solver_names: list[str]) -> list[dict]:
    nodes, k, ke, build = _matrices(points, cache)
    n = int(round(np.sqrt(points / 6)))
    rows = []
    for physics, a, d in (("thermal", k, 1), ("elastic", ke, 2)):
        if physics not in physics_names:
            continue
        fixed = np.flatnonzero(np.repeat(nodes[:, 0] < 1e-12, d))
        c = Constraints(a.shape[0])
        c.fix(fixed, 0.0)
        t = c.matrix()
        reduced = (t.T @ a @ t).tocsr()
        b = np.ones(reduced.shape[0])
        modes = rigid_modes(nodes, "planar") if d == 2 else {"uniform": np.ones(a.shape[0])}
        near_null = reduced_modes(t, modes)
        auto = make_solver("auto", reduced.shape[0]).name
        results = {}
        for name, solver, nn in (("superlu", DirectSolver(), None), ("amg", AMGSolver(), near_null)):
            if name not in solver_names or (name == "superlu" and reduced.shape[0] > direct_max):
                continue
            best = None
            for i in range(repeat):
                r = _run(solver, reduced, b, nn)
                if best is None or r["setup"] + r["solve"] < best["setup"] + best["solve"]:
                    best = r
                if i == 0 and r["setup"] + r["solve"] > 30.0 and repeat <= 3:
                    break
            results[name] = best
        x_ref = results.get("superlu", {}).get("x")
        for name, r in results.items():
            diff = (float(np.abs(r["x"] - x_ref).max() / np.abs(x_ref).max())
                    if x_ref is not None and name != "superlu" else float("nan"))
            rows.append(dict(points=_points(cache, n), unknowns=reduced.shape[0], nnz=reduced.nnz, physics=physics,
                             solver=name, auto=auto, build=build, diff=diff,
                             **{key: v for key, v in r.items() if key != "x"}))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 30_000, 100_000, 1_000_000],
                    help="target numbers of material points")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--direct-max-unknowns", type=int, default=200_000)
    ap.add_argument("--physics", nargs="+", default=["thermal", "elastic"], choices=["thermal", "elastic"])
    ap.add_argument("--solvers", nargs="+", default=["superlu", "amg"], choices=["superlu", "amg"])
    ap.add_argument("--cache", type=Path, default=Path("/tmp/lmesim_bench_solvers"))
    args = ap.parse_args()
    print(f"# {platform.machine()} {platform.processor()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'default')}")
    print("| material points | problem | unknowns | nnz | solver | setup [s] | solve [s] | total [s] | "
          "peak memory [GiB] | residual | CG its | vs SuperLU | auto picks |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for size in args.sizes:
        for r in bench(size, args.cache, args.repeat, args.direct_max_unknowns, args.physics, args.solvers):
            its = "" if r["its"] is None else str(r["its"])
            diff = "" if np.isnan(r["diff"]) else f"{r['diff']:.1e}"
            print(f"| {r['points']:,} | {r['physics']} | {r['unknowns']:,} | {r['nnz']:,} | {r['solver']} | "
                  f"{r['setup']:.3f} | {r['solve']:.3f} | {r['setup'] + r['solve']:.3f} | {r['peak']:.2f} | "
                  f"{r['residual']:.1e} | {its} | {diff} | {r['auto']} |", flush=True)


if __name__ == "__main__":
    main()
