"""The two O(1) scatters of the assembly compared: a column map per block of rows (what
``lmesim.assembly.scatter`` uses) against entry positions precomputed per (point, pair).

Run: ``.venv/bin/python benchmarks/bench_scatter_variants.py [--sizes 10000 100000] [--threads 1 2]``.
Both variants assemble isotropic conduction and plane-strain elasticity with the same
contractions, so only the way an entry's position is found differs. The positions are
stored per node-adjacency entry ``t`` (row node ``a``, point ``p``): the rank in row ``a``
of each of ``p``'s nodes, int32, ``sum_p k_p^2`` of them. Best of ``--repeat`` after a
warm-up (wall, and process CPU time in parentheses); each variant's result is checked
against the library's before it is timed.
"""

import argparse
import logging
import time

import numba
import numpy as np
from numba import njit, prange

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes

log = logging.getLogger("bench_scatter_variants")


@njit(cache=True, parallel=True)
def positions(indptr, indices, offsets, nbr, node_ptr, node_points, stride):  # pragma: no cover - compiled
    """Per node-adjacency entry t: ``pos_ptr`` (T+1,) and the ranks (sum_t k_p,) int32."""
    n = node_ptr.shape[0] - 1
    ntot = node_ptr[n]
    pos_ptr = np.zeros(ntot + 1, dtype=np.int64)
    for t in range(ntot):
        p = node_points[t]
        pos_ptr[t + 1] = pos_ptr[t] + offsets[p + 1] - offsets[p]
    ranks = np.empty(pos_ptr[ntot], dtype=np.int32)
    nblocks = min(n, 64)
    for blk in prange(nblocks):
        colmap = np.empty(n, dtype=np.int32)
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            start = indptr[a * stride]
            for j in range((indptr[a * stride + 1] - start) // stride):
                colmap[indices[start + stride * j] // stride] = j
            for t in range(node_ptr[a], node_ptr[a + 1]):
                p = node_points[t]
                for e in range(offsets[p], offsets[p + 1]):
                    ranks[pos_ptr[t] + e - offsets[p]] = colmap[nbr[e]]
    return pos_ptr, ranks


@njit(cache=True, parallel=True)
def isotropic_positions(indptr, offsets, node_ptr, node_points, node_entries, pos_ptr, ranks, test_op, trial_op,
                        coef):  # pragma: no cover - compiled
    n = node_ptr.shape[0] - 1
    q = test_op.shape[1]
    data = np.zeros(indptr[n])
    for a in prange(n):
        start = indptr[a]
        for t in range(node_ptr[a], node_ptr[a + 1]):
            p = node_points[t]
            ea = node_entries[t]
            base = pos_ptr[t] - offsets[p]
            if q == 2:  # unrolled, as the library's kernel
                c0, c1 = coef[p] * test_op[ea, 0], coef[p] * test_op[ea, 1]
                for eb in range(offsets[p], offsets[p + 1]):
                    data[start + ranks[base + eb]] += c0 * trial_op[eb, 0] + c1 * trial_op[eb, 1]
                continue
            for eb in range(offsets[p], offsets[p + 1]):
                s = 0.0
                for k in range(q):
                    s += test_op[ea, k] * trial_op[eb, k]
                data[start + ranks[base + eb]] += coef[p] * s
    return data


@njit(cache=True, parallel=True)
def vector_positions(indptr, offsets, node_ptr, node_points, node_entries, pos_ptr, ranks, test_grad, trial_grad,
                     tangent):  # pragma: no cover - compiled
    """Planar (no hoop) vector form, ncomp = d."""
    d = test_grad.shape[1]
    n = node_ptr.shape[0] - 1
    data = np.zeros(indptr[n * d])
    for a in prange(n):
        C = np.empty((d, d, d))
        for t in range(node_ptr[a], node_ptr[a + 1]):
            p = node_points[t]
            ea = node_entries[t]
            for i in range(d):
                for j in range(d):
                    for l in range(d):
                        s = 0.0
                        for k in range(d):
                            s += test_grad[ea, k] * tangent[p, i, k, j, l]
                        C[i, j, l] = s
            base = pos_ptr[t] - offsets[p]
            if d == 2:  # unrolled, as the library's kernel
                s0, s1 = indptr[a * 2], indptr[a * 2 + 1]
                c000, c001, c010, c011 = C[0, 0, 0], C[0, 0, 1], C[0, 1, 0], C[0, 1, 1]
                c100, c101, c110, c111 = C[1, 0, 0], C[1, 0, 1], C[1, 1, 0], C[1, 1, 1]
                for eb in range(offsets[p], offsets[p + 1]):
                    col = 2 * ranks[base + eb]
                    g0, g1 = trial_grad[eb, 0], trial_grad[eb, 1]
                    data[s0 + col] += c000 * g0 + c001 * g1
                    data[s0 + col + 1] += c010 * g0 + c011 * g1
                    data[s1 + col] += c100 * g0 + c101 * g1
                    data[s1 + col + 1] += c110 * g0 + c111 * g1
                continue
            for eb in range(offsets[p], offsets[p + 1]):
                col = d * ranks[base + eb]
                for i in range(d):
                    r = indptr[a * d + i] + col
                    for j in range(d):
                        s = 0.0
                        for l in range(d):
                            s += C[i, j, l] * trial_grad[eb, l]
                        data[r + j] += s
    return data


class _Timing:
    """Best wall and best process CPU time (s) of several calls; prints as ``wall (cpu)``."""

    def __init__(self, wall: float, cpu: float):
        self.wall, self.cpu = wall, cpu

    def __format__(self, spec: str) -> str:
        return f"{self.wall:{spec}} ({self.cpu:{spec}})"


def _best(repeat, fn, *args):
    fn(*args)
    wall = cpu = float("inf")
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn(*args)
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return _Timing(wall, cpu), out


def compare(bb: BodyBasis, threads: int, repeat: int) -> str:
    """One table row: both variants, thermal and elastic, on ``threads`` threads."""
    numba.set_num_threads(threads)
    disc, sf = bb.disc, bb.sf
    w = disc.points.weight * 46.0
    rand = np.random.default_rng(0).standard_normal((1, 3, 3, 3, 3))
    tangent = np.ascontiguousarray(disc.points.weight[:, None, None, None, None] * rand)
    zeros = np.zeros(sf.indices.size)
    p1, p2 = SparsityPattern(sf, 1), SparsityPattern(sf, 2)
    t_m1, k1 = _best(repeat, p1.isotropic_data, sf, bb.test_grads, sf.grads, w)
    t_m2, k2 = _best(repeat, p2.vector_data, sf, bb.test_grads, sf.grads, zeros, zeros, tangent)
    t_b, (ptr, ranks) = _best(1, positions, p1.indptr, p1.indices, sf.offsets, sf.indices, p1.node_ptr,
                              p1.node_points, 1)
    adj = (sf.offsets, p1.node_ptr, p1.node_points, p1.node_entries, ptr, ranks, bb.test_grads, sf.grads)
    t_p1, d1 = _best(repeat, isotropic_positions, p1.indptr, *adj, w)
    t_p2, d2 = _best(repeat, vector_positions, p2.indptr, *adj, tangent)
    np.testing.assert_allclose(d1, k1, rtol=1e-10, atol=1e-12 * np.abs(k1).max())
    np.testing.assert_allclose(d2, k2, rtol=1e-10, atol=1e-12 * np.abs(k2).max())
    mem_map = 64 * (sf.n_nodes + 1) * 4 / 1e6  # one int32 column map per block of rows (transient)
    mem_pos = (ptr.nbytes + ranks.nbytes) / 1e6
    return (f"| {disc.points.count:,} | {threads} | {t_m1:.3f} / {t_p1:.3f} | {t_m2:.3f} / {t_p2:.3f} | {t_b:.3f} | "
            f"{mem_map:.1f} / {mem_pos:.0f} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    log.info("| material points | threads | thermal: map / positions, wall (CPU) [s] | elastic: map / positions [s] | "
             "positions build [s] | extra memory: map / positions [MB] |")
    log.info("|---|---|---|---|---|---|")
    for size in args.sizes:
        n = max(2, int(round(np.sqrt(size / 6))))
        bb = BodyBasis.build(Discretization.build(rectangle_nodes([0, 0], [1, 1], [n, n], 0.2, 1)), 1.8)
        for threads in args.threads:
            log.info("%s", compare(bb, threads, args.repeat))


if __name__ == "__main__":
    main()
