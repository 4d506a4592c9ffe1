"""Newton iterations of the real coupled pipeline: a thermomechanical case stepped as a run steps it.

A P265GH cylinder (axisymmetric, conduction on, gamma 1.8, one material point per triangle,
r 10 mm, h 30 mm) stands on a rigid plane through contact (augmented Lagrangian) and is
pressed by a force-driven rigid platen into plasticity, quasi-static, with convection on the
outer surface: every term of issue 15 is in the loop. The case is prepared by
``lmesim.app.runner.prepare`` and stepped by the analysis's own ``steps()``; the time of the
steps (the initial state excluded) over the Newton iterations they took (each a tangent, a
factorisation and a solve; the final residual check of each step is counted in the
evaluations, not as an iteration) is the cost of one iteration, split by wrapping the
pipeline's parts:

* evaluation: every term's ``evaluate`` (the body's constitutive update and residual, contact,
  convection), line-search trials included;
* assembly: ``CoupledProblem.tangent_data`` (every term's tangent values into the pattern);
* factorisation: ``ReducedTangent.factorize`` (the map into the solver's arrays, the scaling
  and the numeric factorisation);
* solve: ``ReducedFactor.solve`` with its residual check;
* the rest (constraints, Newton bookkeeping, commits).

Run: ``python benchmarks/bench_coupled_step.py [--divisions 40 120] [--steps 4] [--volumetric
nodal_patch|pointwise] [--points 1]`` (the default has 14,883 unknowns: 41 x 121 nodes x 3 dofs).
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

from part_timer import PartTimer

from lmesim.app.runner import prepare
from lmesim.io.case import load_case
from lmesim.physics.terms import Term
from lmesim.solvers import coupled, reduction

CASE = """
[case]
name = "bench_step"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.01
length_m = 0.03
divisions = [{nr}, {nz}]
points_per_simplex = {points}

[basis]
gamma = 1.8
volumetric = "{volumetric}"
{support_tol}
[material]
preset = "P265GH_table_4_3"

[time]
end_s = {end}
dt_s = 0.1
dt_max_s = 0.1

[[bc]]
type = "contact_plane"
name = "anvil"
region = "z_min"
point_m = [0.0, 0.0]
normal = [0.0, 1.0]

[[bc]]
type = "rigid_platen"
region = "z_max"
name = "ram"
component = "z"
force_N = {{times_s = [0.0, 1.0], values = [0.0, -1.5e5]}}

[[bc]]
type = "convection"
region = "r_max"
h_W_m2K = 15.0
air_temperature_K = 293.15
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--divisions", type=int, nargs=2, default=[40, 120])
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--volumetric", default="nodal_patch", choices=("nodal_patch", "pointwise"))
    parser.add_argument("--points", type=int, default=1, help="material points per triangle")
    parser.add_argument("--case", default=None,
                        help="a thermomechanical case file to step instead (e.g. examples/taylor_bar.toml): "
                             "its first --steps steps, with --volumetric (and --points if given explicitly)")
    parser.add_argument("--reuse-tangent", choices=("on", "off"), default=None,
                        help="modified Newton iterations with a kept factor (solver.reuse_tangent; default: the "
                             "case's)")
    parser.add_argument("--support-tol", type=float, default=None,
                        help="the basis's support truncation TOL (basis.support_tol; default: the case's)")
    parser.add_argument("--reuse-contraction", type=float, default=None,
                        help="largest ratio of successive residual norms at which a kept tangent's step is "
                             "taken (default: the case's)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    if args.case is not None:
        case = load_case(args.case)
        t = case["time"]
        overrides = {"basis": {"volumetric": args.volumetric},
                     "time": {"end_s": args.steps * t["dt_s"], "dt_max_s": t["dt_s"]}}
        if args.support_tol is not None:
            overrides["basis"]["support_tol"] = args.support_tol
        if "--points" in sys.argv:
            overrides["geometry"] = {"points_per_simplex": args.points}
        analysis = prepare(load_case(args.case, overrides))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "case.toml"
            path.write_text(CASE.format(nr=args.divisions[0], nz=args.divisions[1], end=0.1 * args.steps,
                                       volumetric=args.volumetric, points=args.points,
                                       support_tol="" if args.support_tol is None else
                                       f"support_tol = {args.support_tol!r}\n"))
            analysis = prepare(load_case(path))
    t_prepare = time.perf_counter() - t0
    problems = list(analysis._problems.values())
    if args.reuse_tangent is not None:
        for p in problems:
            p.newton_settings.reuse_tangent = args.reuse_tangent == "on"
    if args.reuse_contraction is not None:
        for p in problems:
            p.newton_settings.reuse_contraction = args.reuse_contraction
    timer = PartTimer()
    spent, calls = timer.spent, timer.calls
    timed = timer.wrap

    for term in {type(t) for p in analysis._problems.values() for t in p.terms}:
        assert issubclass(term, Term)
        timed(term, "evaluate", "evaluation")
    timed(coupled.CoupledProblem, "tangent_data", "assembly")
    timed(reduction.ReducedTangent, "factorize", "factorisation")
    timed(reduction.ReducedFactor, "solve", "solve")
    steps = analysis.steps()
    t0 = time.perf_counter()
    next(steps)  # the initial state
    t_initial = time.perf_counter() - t0
    timer.reset()
    checks = 0
    t0 = time.perf_counter()
    for step in steps:
        checks += step.state["report"].iterations
    wall = time.perf_counter() - t0
    fresh = calls["factorisation"]
    reused = sum(p.kept.reused for p in problems)
    iterations = fresh + reused
    n = analysis.problem.n_free
    print(f"machine: {platform.machine()} {platform.processor() or ''}, Python {platform.python_version()}")
    print(f"unknowns {analysis.body.size} (reduced {n}), material points {analysis.disc.points.count}, "
          f"solver {analysis.problem.linear_solver_name}, volumetric {args.volumetric}, "
          f"tangent entries {analysis.body.pattern.nnz}, support_tol {analysis.bb.basis.support_tol:g}")
    print(f"prepare {t_prepare:.2f} s, initial state {t_initial:.2f} s; {args.steps} steps, {iterations} Newton "
          f"iterations ({fresh} with a fresh tangent, {reused} with a kept one; {checks} residual checks) in "
          f"{wall:.2f} s: {wall / max(iterations, 1):.3f} s per iteration, {wall / args.steps:.3f} s per step, "
          f"reuse_tangent {problems[0].newton_settings.reuse_tangent}")
    rest = wall
    for key in ("evaluation", "assembly", "factorisation", "solve"):
        rest -= spent[key]
        print(f"  {key:13s} {spent[key] / max(iterations, 1):.3f} s per iteration ({calls[key]} calls)")
    print(f"  {'rest':13s} {rest / max(iterations, 1):.3f} s per iteration")


if __name__ == "__main__":
    main()
