"""The support truncation TOL's section of ``docs/validation.md``: its effect on accuracy and cost.

The LME shape functions are truncated where ``p_a < TOL``, i.e. beyond ``h sqrt(-ln TOL / gamma)``
(formulation notes §1). The section measures what the truncation costs in accuracy on the
conduction plate (against the closed-form slab solution) and on two shipped coupled cases at
full size (the sticking upsetting's end force, the Taylor bar's final shape), at the default
:data:`lmesim.basis.lme.DEFAULT_SUPPORT_TOL` and at 1e-10. Rerun alone with
``python -m lmesim.app.validate_support --out runs/validate --report docs/validation.md``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from lmesim.app.examples import examples_dir
from lmesim.app.report import run_for_report, splice_script
from lmesim.app.validate import PLATE, PROBES_X, plate_history
from lmesim.basis.body import BodyBasis
from lmesim.basis.lme import DEFAULT_SUPPORT_TOL, FLOOR_FROM_GAMMA, MIN_DEFAULT_SUPPORT_RADIUS
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes
from lmesim.geometry.regions import node_mask
from lmesim.physics.analytic import slab_step_temperature
from lmesim.physics.conditions import NodalValue
from lmesim.solvers.stepping import time_grid
from lmesim.solvers.thermal import ThermalProblem

HEADING = "## Support truncation TOL: accuracy and cost"
#: the tolerances of the coupled comparison: the previous default, and the default (None: the key left out)
COUPLED_TOLS = (1e-10, None)


def conduction_rows() -> list[str]:
    """The conduction plate's probe error (K, against the slab solution), mean neighbour count and
    basis time (s) at five TOLs."""
    rows = ["| support TOL | mean neighbours | conduction plate max probe error [K] | basis time [s] |",
            "|---|---|---|---|"]
    times = time_grid(7200.0, 10.0, 0.2, 1.1)
    p = PLATE
    alpha = p["cond"] / (p["rho"] * p["cap"])
    exact = slab_step_temperature(np.array(PROBES_X)[None, :], times[1:, None], p["length"], alpha, p["t0"], p["t1"])
    for tol in (1e-4, 1e-6, 1e-8, 1e-10, 1e-14):
        disc = Discretization.build(rectangle_nodes([0, 0], [0.3, 0.1], [30, 10], 0.2, 5))
        t0 = time.perf_counter()
        bb = BodyBasis.build(disc, 1.8, support_tol=tol)
        dt = time.perf_counter() - t0
        pr = ThermalProblem(bb, p["rho"], p["cap"], p["cond"], [NodalValue(node_mask(disc, "x_min"), p["t1"])])
        err = np.abs(plate_history(pr, times)[1:] - exact).max()
        rows.append(f"| {tol:.0e} | {bb.sf.neighbour_counts().mean():.1f} | {err:.3f} | {dt:.3f} |")
    return rows


def coupled_rows(out: Path) -> list[str]:
    """The sticking upsetting (10 x 20, 3 points per triangle) and the Taylor bar at each of
    :data:`COUPLED_TOLS`, full size, plots off; the TOL column is the one the run used."""
    rows = ["| support TOL | upsetting end force [N] | upsetting wall [s] | Taylor bar final length [mm] | "
            "mushroom radius [mm] | energy residual | Taylor bar wall [s] |", "|---|---|---|---|---|---|---|"]
    for tol in COUPLED_TOLS:
        ov = {"output": {"plots": False}}
        if tol is not None:
            ov["basis"] = {"support_tol": tol}
        tag = "default" if tol is None else f"{tol:.0e}"
        up = run_for_report(examples_dir() / "hot_upsetting.toml", out / f"hot_upsetting_tol_{tag}",
                            overrides=ov, progress=False)
        tb = run_for_report(examples_dir() / "taylor_bar.toml", out / f"taylor_bar_tol_{tag}",
                            overrides=ov, progress=False)
        force = abs(up["metrics"]["platen_force_N:ram"])
        m = tb["metrics"]
        used = f"{up['support_tol']:.0e}" + (" (default)" if tol is None else "")
        rows.append(f"| {used} | {force:.2f} | {up['wall_time_s']:.1f} | {m['final_length_mm']:.4f} | "
                    f"{m['mushroom_radius_mm']:.4f} | {m['energy_relative_residual']:.3e} | {tb['wall_time_s']:.1f} |")
    return rows


def support_tol_section(out: Path) -> str:
    """The whole section (markdown), from its runs under ``out``."""
    return f"""{HEADING}

Conduction plate, 30 x 10 divisions perturbed by 0.2, gamma 1.8:

{chr(10).join(conduction_rows())}

On this problem the truncation barely touches the accuracy (the error is the
discretisation's, not the truncation's), while the neighbour count, and with it
the basis, assembly and memory cost, grows as sqrt(-ln TOL) squared.

The shipped coupled cases at full size (both at gamma 1.0), at the previous default 1e-10 and
at the default (the key left out; `examples/hot_upsetting.toml`: 10 x 20 divisions, 3 points
per triangle; `examples/taylor_bar.toml`; wall times on the shared 2-core machine, noisy):

{chr(10).join(coupled_rows(out))}

The truncated functions are still exact partitions of unity with linear reproduction on their
truncated neighbourhoods (the LME problem is solved on them), so the truncation perturbs the
values by a small multiple of TOL (`tests/basis/test_lme.py`) and the results by far less than
the discretisation error. The default {DEFAULT_SUPPORT_TOL:.0e} has 0.6 x the neighbours of 1e-10
at gamma 1.8; at 1e4 unknowns a coupled Newton step costs 15-26 % less (`docs/performance.md`).
From gamma {FLOOR_FROM_GAMMA:.2f} the default TOL is smaller, so that the support radius stays
{MIN_DEFAULT_SUPPORT_RADIUS:g} h (`basis/lme.py` `default_support_tol`; from gamma 7.1 that is wider
than 1e-10 gave).

"""


def main(argv: list[str] | None = None) -> int:
    return splice_script(__doc__, HEADING, support_tol_section, argv)


if __name__ == "__main__":
    from lmesim.app.report import run_script

    run_script(main)
