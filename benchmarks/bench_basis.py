"""Basis evaluation throughput: material points per second per core (2D and 3D).

Run: ``.venv/bin/python benchmarks/bench_basis.py [--sizes 10000 100000] [--repeat 3]``.
Single-threaded (NUMBA_NUM_THREADS=1) so the figure is per core. The headline figure
is "search+LME": neighbour search (host-simplex vertices included) plus the multiplier
solve with values and gradients, through the public ``LMEBasis`` API, best of
``--repeat`` runs (wall time; also the process CPU time, which a busy shared machine
inflates less). ``--reference`` also times the previous path (scipy KD-tree search
and the reference kernel of ``lmesim.basis.kernels_reference``) on the same points and
reports the largest difference of the values and gradients.
"""

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
# idle OpenBLAS threads would spin on the other core and count in the process CPU time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import logging  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from lmesim.basis.lme import LMEBasis  # noqa: E402
from lmesim.geometry.discretization import Discretization  # noqa: E402
from lmesim.geometry.nodesets import grid_nodes  # noqa: E402

log = logging.getLogger("bench_basis")


def _problem(dim: int, target_points: int):
    per_simplex = 3 if dim == 2 else 4
    simplices_per_cell = 2 if dim == 2 else 6
    cells = target_points / (per_simplex * simplices_per_cell)
    n = max(2, int(round(cells ** (1.0 / dim))))
    nodes = grid_nodes([0.0] * dim, [1.0] * dim, [n] * dim, 0.2, 1)
    disc = Discretization.build(nodes, points_per_simplex=per_simplex)
    mp = disc.points
    return nodes, mp.x, mp.h, disc.simplices[mp.simplex]


def _best(fn, repeat: int, cpu: list | None = None):
    """Best wall time of ``repeat`` calls (and, into ``cpu``, the best process CPU time)."""
    best, best_cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    if cpu is not None:
        cpu.append(best_cpu)
    return best, out


def _reference_path(basis: LMEBasis, x, h, required):
    """The previous implementation: KD-tree search, then the reference kernel."""
    from lmesim.basis.kernels_reference import lme_evaluate_reference
    from lmesim.basis.neighbours import find_neighbours_kdtree, support_radius

    radius = support_radius(h, basis.gamma, basis.support_tol)
    off, idx = find_neighbours_kdtree(basis.nodes, x, radius, required)
    lam = np.zeros_like(x)
    vals, grads, status, _ = lme_evaluate_reference(x, h, np.full(len(h), basis.gamma), basis.nodes, off, idx,
                                                    lam, basis.newton_tol, basis.max_iter)
    return off, idx, vals, grads, status


def _condition(sf, x, h, nodes, q: int) -> float:
    """Condition number of J = sum p y y^T - r r^T at point q."""
    s = slice(sf.offsets[q], sf.offsets[q + 1])
    p, y = sf.values[s], (x[q] - nodes[sf.indices[s]]) / h[q]
    r = p @ y
    return float(np.linalg.cond((p[:, None] * y).T @ y - np.outer(r, r)))


def bench(dim: int, target_points: int, gamma: float, repeat: int, reference: bool) -> dict:
    nodes, x, h, required = _problem(dim, target_points)
    basis = LMEBasis(nodes, gamma)
    basis.evaluate(x[:10], h[:10], required=required[:10])  # compile / load cache
    t_search, nbr = _best(lambda: basis.neighbourhoods(x, h, required), repeat)
    t_lme, sf = _best(lambda: basis.evaluate(x, h, required=required, neighbours=nbr), repeat)
    cpu: list = []
    t_total, _ = _best(lambda: basis.evaluate(x, h, required=required), repeat, cpu)
    t_warm, warm = _best(lambda: basis.evaluate(x, h, neighbours=nbr, lam0=sf.lam), repeat)
    m = len(h)
    row = dict(dim=dim, gamma=gamma, points=m, nodes=len(nodes),
               neighbours=float(sf.neighbour_counts().mean()), iterations=float(sf.iterations.mean()),
               search_s=t_search, lme_s=t_lme, total_s=t_total, lme_rate=m / t_lme, total_rate=m / t_total,
               total_cpu_rate=m / cpu[0],
               warm_rate=m / t_warm, warm_iterations=float(warm.iterations.mean()))
    if reference:
        _reference_path(basis, x[:10], h[:10], required[:10])  # compile / load cache
        ref_cpu: list = []
        t_ref, (off, idx, vals, grads, status) = _best(lambda: _reference_path(basis, x, h, required), repeat,
                                                       ref_cpu)
        row["reference_rate"] = m / t_ref
        row["reference_cpu_rate"] = m / ref_cpu[0]
        # Compare entry by entry after sorting each row by node index (the order may differ).
        same = np.array_equal(off, sf.offsets)
        if same:
            rows = np.repeat(np.arange(m), np.diff(off))
            o_ref = np.lexsort((idx, rows))
            o_new = np.lexsort((sf.indices, rows))
            same = np.array_equal(idx[o_ref], sf.indices[o_new])
        row["same_sets"] = bool(same)
        # Points where the reference kernel alone failed (slivers) are retried by evaluate
        # from the barycentric multiplier: compare the others.
        row["reference_failed"] = int(np.count_nonzero(status))
        row["diff_values"] = row["diff_grads"] = row["far_ratio"] = np.nan
        row["far"] = -1
        if same:
            r_ref = rows[o_ref]
            ok = status[r_ref] == 0
            row["diff_values"] = float(np.abs(vals[o_ref] - sf.values[o_new])[ok].max())
            # gradients relative to the point's largest (they scale like 1/h)
            peak = np.zeros(m)
            np.maximum.at(peak, r_ref[ok], np.abs(grads[o_ref][ok]).max(axis=1))
            dg = np.zeros(m)
            np.maximum.at(dg, r_ref[ok], np.abs(grads[o_ref] - sf.grads[o_new])[ok].max(axis=1))
            dg = np.divide(dg, peak, out=np.zeros(m), where=peak > 0)
            row["diff_grads"] = float(dg.max())
            # beyond 1e-12: compare with the Newton tolerance times cond(J), the precision
            # to which the stop |r| < tol defines the multiplier
            far = np.flatnonzero(dg > 1e-12)
            row["far"] = far.size
            row["far_ratio"] = max((dg[q] / (basis.newton_tol * _condition(sf, x, h, nodes, q)) for q in far),
                                   default=0.0)
    return row


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--dims", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--gamma", type=float, default=1.8)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--reference", action="store_true", help="also time the previous KD-tree + kernel path")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    log.info("# %s %s, Python %s, NUMBA_NUM_THREADS=%s, best of %d", platform.machine(), platform.processor(),
             platform.python_version(), os.environ["NUMBA_NUM_THREADS"], args.repeat)
    head = ("| dim | gamma | material points | nodes | mean neighbours | Newton its | search [s] | LME [s] | "
            "LME pts/s | search+LME [s] | search+LME pts/s | search+LME pts/s (CPU time) | warm-start pts/s (its) |")
    if args.reference:
        head += (" previous path pts/s (CPU time) | speed-up (CPU time) | same sets | max diff values | "
                 "max diff grads (rel.) | points > 1e-12 (max diff / (tol cond J)) | retried |")
    log.info(head)
    log.info("|" + "---|" * (head.count("|") - 1))
    for dim in args.dims:
        for size in args.sizes:
            r = bench(dim, size, args.gamma, args.repeat, args.reference)
            line = (f"| {r['dim']}D | {r['gamma']} | {r['points']:,} | {r['nodes']:,} | {r['neighbours']:.1f} | "
                    f"{r['iterations']:.1f} | {r['search_s']:.3f} | {r['lme_s']:.3f} | {r['lme_rate']:,.0f} | "
                    f"{r['total_s']:.3f} | {r['total_rate']:,.0f} | {r['total_cpu_rate']:,.0f} | {r['warm_rate']:,.0f} "
                    f"({r['warm_iterations']:.1f}) |")
            if args.reference:
                line += (f" {r['reference_rate']:,.0f} ({r['reference_cpu_rate']:,.0f}) | "
                         f"{r['total_cpu_rate'] / r['reference_cpu_rate']:.1f} | {r['same_sets']} | "
                         f"{r['diff_values']:.1e} | {r['diff_grads']:.1e} | {r['far']} ({r['far_ratio']:.2f}) | "
                         f"{r['reference_failed']} |")
            log.info(line)


if __name__ == "__main__":
    main()
