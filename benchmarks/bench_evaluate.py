"""One residual evaluation of the coupled body (``CoupledBody.evaluate(..., tangent=False)``), split.

The case of ``bench_coupled_step.py`` (a P265GH cylinder pressed into plasticity on a rigid plane,
nodal-patch volume change, one material point per triangle) is prepared and stepped by its own
``steps()`` for ``--steps`` steps; the arguments of the body's last evaluation (a copy of the
start-of-step material points, the trial dofs, dt and the lagged heat) are kept, and the same evaluation is
repeated ``--repeat`` times on them: the residual-only evaluation that a line-search trial and
a kept-tangent iteration pay for. Reported: the best and the median time of a whole evaluation,
and the split between the constitutive update (``ConstitutiveUpdate.evaluate``), the patch
projection (``VolumeAveraging.apply``), the internal forces (``kinematics.internal_force``, eq.
2.69a) and the rest (kinematics, conduction, heat), by wrapping those parts.

Run: ``python benchmarks/bench_evaluate.py [--divisions 32 100] [--steps 9] [--repeat 15]
[--support-tol 1e-6]``.
"""

from __future__ import annotations

import argparse
import copy
import platform
import statistics
import tempfile
import time
from pathlib import Path

from bench_coupled_step import CASE
from part_timer import PartTimer

from lmesim.app.runner import prepare
from lmesim.io.case import load_case
from lmesim.materials.state import ConstitutiveUpdate
from lmesim.physics import thermomechanics
from lmesim.physics.thermomechanics import CoupledBody
from lmesim.physics.volumetric import VolumeAveraging


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--divisions", type=int, nargs=2, default=[32, 100])
    parser.add_argument("--steps", type=int, default=9, help="steps before the timed evaluation (the "
                        "default case yields from about step 7)")
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--support-tol", type=float, default=None,
                        help="the basis's support truncation TOL (basis.support_tol; default: lmesim's)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "case.toml"
        path.write_text(CASE.format(nr=args.divisions[0], nz=args.divisions[1], end=0.1 * (args.steps + 1),
                                   volumetric="nodal_patch", points=1,
                                   support_tol="" if args.support_tol is None else
                                   f"support_tol = {args.support_tol!r}\n"))
        analysis = prepare(load_case(path))
    last: dict[str, tuple] = {}
    real = CoupledBody.evaluate

    def keep(self, store, z, dt, heat=None, tangent=True):
        # a copy: the step's commit overwrites the store in place
        last["call"] = (self, copy.deepcopy(store), z.copy(), dt, None if heat is None else heat.copy())
        return real(self, store, z, dt, heat, tangent)

    CoupledBody.evaluate = keep
    steps = analysis.steps()
    for _ in range(args.steps + 1):  # the initial state, then the steps
        next(steps)
    CoupledBody.evaluate = real
    body, store, z, dt, heat = last["call"]
    timer = PartTimer()
    timer.wrap(ConstitutiveUpdate, "evaluate", "constitutive update")
    timer.wrap(VolumeAveraging, "apply", "patch projection")
    timer.wrap(thermomechanics, "internal_force", "internal forces")
    body.evaluate(store, z, dt, heat, tangent=False)  # warm
    timer.reset()
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        body.evaluate(store, z, dt, heat, tangent=False)
        times.append(time.perf_counter() - t0)
    total = sum(times)
    print(f"machine: {platform.machine()} {platform.processor() or ''}, Python {platform.python_version()}")
    plastic = int((store["p"] > 0.0).sum())
    print(f"unknowns {analysis.body.size}, material points {analysis.disc.points.count}, support_tol "
          f"{analysis.bb.basis.support_tol:g}, after {args.steps} steps ({plastic} points plastic at the "
          f"start of the step)")
    print(f"evaluate(tangent=False): best {1e3 * min(times):.1f} ms, median {1e3 * statistics.median(times):.1f} ms "
          f"({args.repeat} calls)")
    rest = total
    for key in ("constitutive update", "patch projection", "internal forces"):
        rest -= timer.spent[key]
        print(f"  {key:20s} {1e3 * timer.spent[key] / args.repeat:.1f} ms per evaluation (mean)")
    print(f"  {'rest':20s} {1e3 * rest / args.repeat:.1f} ms per evaluation (mean)")


if __name__ == "__main__":
    main()
