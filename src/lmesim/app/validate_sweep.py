"""Validation of the sweeps (issue 18): the shipped sweeps at full size, as a section of docs/validation.md.

Run alone: ``python -m lmesim.app.validate_sweep --out runs/validate --report docs/validation.md``
(splices its section into the report); ``make validate`` runs it with the rest. The two shipped
sweeps run through ``lmesim.sweep`` on a local Dask cluster: the Taylor bar over five impact
velocities and the weld's process window, 3 x 3 over rotation speed and friction pressure, each
variant the whole weld of ``examples/rfw_p265gh.toml``. A sweep directory that an earlier
``make validate`` completed is read back (the completed variants of the same case are skipped).
One variant of each sweep is rerun alone through ``run_case`` on its ``case.toml`` and its
metrics are compared with the sweep's.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import shutil
import time
from pathlib import Path
from typing import Any

import lmesim
from lmesim.app.examples import examples_dir
from lmesim.app.report import report_arguments, run_for_report, splice_section, stop_if_interrupted
from lmesim.io.keypaths import format_value

log = logging.getLogger(__name__)

HEADING = "## Process-window sweeps (issue 18)"


def _run(name: str, out: Path) -> tuple[Any, float]:
    started = time.perf_counter()
    records = lmesim.sweep(examples_dir() / "sweeps" / f"{name}.toml", out / f"sweep_{name}", progress=False)
    stop_if_interrupted(records.status, f"sweep {name}")
    return records, time.perf_counter() - started


def _alone(records: Any, variant: str, out: Path) -> str:
    """A sentence comparing the sweep's metrics of ``variant`` with the same case run alone."""
    row = next(r for r in records if r["variant"] == variant)
    if row["status"] != "completed":
        return f"Variant {variant} did not complete ({row['message']}): no comparison."
    run_dir = records.out / row["run_dir"]
    alone_dir = out / f"alone_{records.sweep.name}_{variant}"
    if alone_dir.exists():
        shutil.rmtree(alone_dir)
    alone = run_for_report(run_dir / "case.toml", alone_dir, progress=False)["metrics"]
    swept = json.loads((run_dir / "summary.json").read_text())["metrics"]
    worst = max((abs(alone[k] - v) / abs(v) for k, v in swept.items() if isinstance(v, float) and v), default=0.0)
    same = alone == swept
    return (f"Variant {variant} rerun alone (`lmesim run {row['run_dir']}/case.toml`, all cores): its "
            f"{len(swept)} metrics are {'equal bit for bit' if same else f'within {worst:.1e} relative'} to the "
            "sweep's (one thread per worker).")


def _table(records: Any, columns: list[str]) -> list[str]:
    lines = ["| variant | " + " | ".join(p.name for p in records.sweep.parameters) + " | status | "
             + " | ".join(columns) + " | acceptable | wall [s] |",
             "|---" * (len(records.sweep.parameters) + len(columns) + 4) + "|"]
    for r in records:
        values = [format_value(r[p.name]) for p in records.sweep.parameters]
        cells = ["-" if r.get(c) is None else f"{r[c]:.4g}" for c in columns]
        ok = {True: "yes", False: "no", None: "-"}[r.get("acceptable")]
        wall = "-" if r.get("wall_time_s") is None else f"{r['wall_time_s']:.0f}"
        lines.append(f"| {r['variant']} | {' | '.join(values)} | {r['status']} | {' | '.join(cells)} | {ok} | "
                     f"{wall} |")
    return lines


def _verdicts(records: Any) -> str:
    """Which completed variants each constraint refuses (what closes the window)."""
    done = [r for r in records if r["status"] == "completed"]
    parts = []
    for c in records.sweep.constraints:
        refused = [r["variant"] for r in done if c.holds(r) is False]
        parts.append(f"`{c.text}` refuses {', '.join(refused) if refused else 'none'}")
    accepted = [r["variant"] for r in done if r.get("acceptable") is True]
    others = [f"{r['variant']} {r['status']}: {r['message'].split('; results kept')[0]}" for r in records
              if r["status"] != "completed"]
    return (f"{len(accepted)} of {len(records)} variants are acceptable"
            + (f" ({', '.join(accepted)})" if accepted else "") + "; " + "; ".join(parts) + "."
            + (" Not completed: " + "; ".join(others) + " (docs/welding.md: the cooling-start stall)." if others
               else ""))


def sweep_section(out: Path, figdir: Path) -> str:
    """The report's section: both shipped sweeps at full size, their tables and plots."""
    taylor, taylor_s = _run("taylor_velocity", out)
    rfw, rfw_s = _run("rfw_window", out)
    for records, plot, name in ((taylor, "metrics_vs_impact_velocity_m_s.png", "sweep_taylor_velocity.png"),
                                (rfw, "process_window.png", "sweep_rfw_process_window.png"),
                                (rfw, "window_upset_mm.png", "sweep_rfw_upset.png"),
                                (rfw, "window_peak_temperature_K.png", "sweep_rfw_peak_temperature.png")):
        if (records.out / "plots" / plot).is_file():
            shutil.copyfile(records.out / "plots" / plot, figdir / name)
    reused = sum(r["reused"] for r in (*taylor, *rfw))
    lines = [HEADING, "",
             f"Generated by `python -m lmesim.app.validate_sweep` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}, load {os.getloadavg()[0]:.1f} when written, on a local Dask cluster "
             f"(`lmesim sweep`, docs/sweeps.md). Wall time: Taylor sweep {taylor_s:.0f} s, weld window {rfw_s:.0f} s"
             + (f" ({reused} variants read back from an earlier run)." if reused else "."), "",
             "### Taylor bar over the impact velocity (`examples/sweeps/taylor_velocity.toml`)", "",
             *_table(taylor, ["final_length_mm", "mushroom_radius_mm", "max_eq_plastic_strain", "max_temperature_K"]),
             "", _alone(taylor, "v005", out), "", "![Taylor sweep](figures/sweep_taylor_velocity.png)", "",
             "### Weld process window (`examples/sweeps/rfw_window.toml`)", "",
             "Rotation speed 800 / 1000 / 1200 rpm x friction pressure 30 / 40 / 50 MPa for 12 s, forge 80 MPa, "
             "release and cooling to 100 C, the shipped 8 x 32 model. Acceptable: "
             + ", ".join(f"`{c.text}`" for c in rfw.sweep.constraints) + ".", "",
             *_table(rfw, ["upset_mm", "peak_temperature_K", "haz_width_mm:mid", "max_t85_s",
                           "frictional_energy_J", "energy_relative_residual"]),
             "", _verdicts(rfw), "", _alone(rfw, "v005", out), "",
             "![Process window](figures/sweep_rfw_process_window.png)", "",
             "![Upset over the window](figures/sweep_rfw_upset.png)", "",
             "![Peak temperature over the window](figures/sweep_rfw_peak_temperature.png)", ""]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    out, report, figdir = report_arguments(__doc__, argv)
    splice_section(report, HEADING, sweep_section(out, figdir))
    log.info("wrote %s", report)
    return 0


if __name__ == "__main__":
    from lmesim.app.report import run_script

    run_script(main)
