"""Validation of the rotary friction weld (issue 17): the shipped case at three node densities and
with the three penalty coefficients of thesis Table 5.3, as a section of docs/validation.md.

Run alone: ``python -m lmesim.app.validate_rfw --out runs/validate --report docs/validation.md``
(splices its section into the report); ``make validate`` runs it with the rest. Each run is the
whole weld (friction, forge, release, cooling to 100 C) of ``examples/rfw_p265gh.toml``; the
density study varies ``[geometry] divisions``, the penalty study replaces the augmented
Lagrangian by the thesis's pure penalty ``C E`` per node (eq. 4.2) with C = 1, 10, 100 m.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import time
from pathlib import Path

import numpy as np

from lmesim.app.examples import examples_dir
from lmesim.app.report import run_for_report, source_digest, splice_script

log = logging.getLogger(__name__)

HEADING = "## Rotary friction welding: the whole weld (issue 17)"
DENSITIES = ((4, 16), (8, 32), (16, 64))
PENALTIES = (1.0, 10.0, 100.0)
R_INNER, R_OUTER = 0.020, 0.025


def _case_text(penalty_C_m: float | None) -> str:
    text = (examples_dir() / "rfw_p265gh.toml").read_text()
    if penalty_C_m is not None:
        penalty = f'\nmethod = "penalty"\npenalty_C_m = {penalty_C_m}'
        text = text.replace("bond_from_s = 12.5", "bond_from_s = 12.5" + penalty)
    return text


def weld_run(out: Path, name: str, divisions: tuple[int, int], penalty_C_m: float | None = None) -> dict:
    """Run the weld (or read back a completed run of the same case text) and return its figures."""
    run_dir = out / name
    case_path = out / f"{name}.toml"
    text = _case_text(penalty_C_m).replace("divisions = [8, 32]", f"divisions = [{divisions[0]}, {divisions[1]}]")
    summary_path = run_dir / "summary.json"
    sources = out / f"{name}.sources"
    digest = source_digest()
    if reusable(case_path, text, sources, digest, summary_path):
        log.info("%s: reusing %s", name, run_dir)
        return _figures(json.loads(summary_path.read_text()), run_dir)
    out.mkdir(parents=True, exist_ok=True)
    case_path.write_text(text)
    sources.unlink(missing_ok=True)
    log.info("%s: divisions %s, penalty %s", name, divisions, penalty_C_m or "augmented Lagrangian")
    started = time.perf_counter()
    summary = run_for_report(case_path, run_dir, progress=False)
    summary.setdefault("wall_time_s", time.perf_counter() - started)
    if summary.get("status") == "completed":
        sources.write_text(digest)
    return _figures(summary, run_dir)


def reusable(case_path: Path, text: str, sources: Path, digest: str, summary_path: Path) -> bool:
    """A completed run of the same case text computed by the same sources (``source_digest``)."""
    if not (case_path.exists() and case_path.read_text() == text and summary_path.exists() and sources.exists()):
        return False
    return sources.read_text() == digest and json.loads(summary_path.read_text()).get("status") == "completed"


def _figures(summary: dict, run_dir: Path) -> dict:
    m = summary.get("metrics", {})
    hist = np.genfromtxt(run_dir / "history.csv", delimiter=",", names=True, deletechars="")
    inner, outer = _overhangs(m, run_dir)
    friction_end = hist["time_s"] <= 12.0 + 1e-9
    upset = -hist["platen_u_m:ram"]
    return {"status": summary["status"], "steps": summary.get("steps", 0), "wall_s": summary.get("wall_time_s"),
            "nodes": summary.get("n_nodes"), "upset_mm": float(upset[-1] * 1e3),
            "upset_friction_mm": float(upset[friction_end][-1] * 1e3),
            "peak_K": float(m.get("max_peak_temperature_K", np.nan)),
            "penetration_um": float(m.get("max_penetration_m", np.nan) * 1e6),
            "flash_inner_mm": inner, "flash_outer_mm": outer,
            "haz_mid_mm": float(m.get("haz_width_reference_mm:mid", m.get("haz_width_mm:mid", np.nan))),
            "t85_s": (float(m.get("min_t85_s", np.nan)), float(m.get("max_t85_s", np.nan))),
            "energy": float(summary.get("energy_balance", {}).get("relative_residual", np.nan)),
            "end_s": float(m.get("final_time_s", np.nan)),
            "torque_peak": float(np.max(hist["torque_Nm:weld"][friction_end])),
            "torque_end_friction": float(hist["torque_Nm:weld"][friction_end][-1])}


def _overhangs(metrics: dict, run_dir: Path) -> tuple[float, float]:
    """(inner, outer) radial reach of the flash beyond the reference wall, mm."""
    if "flash_overhang_mm:inner" in metrics:
        return float(metrics["flash_overhang_mm:inner"]), float(metrics["flash_overhang_mm:outer"])
    import meshio

    last = sorted((run_dir / "fields").glob("nodes_*.vtu"))[-1]
    r = meshio.read(last).points[:, 0]
    return float(max(R_INNER - r.min(), 0.0) * 1e3), float(max(r.max() - R_OUTER, 0.0) * 1e3)


def _row(label: str, f: dict) -> str:
    lo, hi = f["t85_s"]
    return (f"| {label} | {f['status']} | {f['upset_friction_mm']:.2f} | {f['upset_mm']:.2f} | {f['peak_K']:.0f} | "
            f"{f['flash_inner_mm']:.2f} / {f['flash_outer_mm']:.2f} | {f['penetration_um']:.3g} | "
            f"{f['haz_mid_mm']:.1f} | {lo:.0f}-{hi:.0f} | {f['torque_peak']:.0f} / {f['torque_end_friction']:.0f} | "
            f"{100 * f['energy']:.2f} | {f['steps']} | {f['wall_s']:.0f} |")


HEADER = ("| run | status | upset at 12 s [mm] | final upset [mm] | peak T [K] | flash in / out [mm] | "
          "max penetration [um] | HAZ width, mid, reference [mm] | t8/5 [s] | friction torque peak / at 12 s [N m] | "
          "energy residual [%] | steps | wall [s] |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def rfw_section(out: Path) -> str:
    """The report's section: the density and penalty studies of the shipped weld."""
    dens = {d: weld_run(out, f"rfw_{d[0]}x{d[1]}", d) for d in DENSITIES}
    pen = {c: weld_run(out, f"rfw_penalty_C{c:g}", DENSITIES[1], c) for c in PENALTIES}
    mid, fine = dens[DENSITIES[1]], dens[DENSITIES[2]]
    total = sum(f["wall_s"] or 0.0 for f in (*dens.values(), *pen.values()))

    def change(key: str) -> float:
        return abs(fine[key] / mid[key] - 1.0) * 100.0

    lines = [HEADING, "",
             f"Generated by `python -m lmesim.app.validate_rfw` on {platform.machine()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()}, load {os.getloadavg()[0]:.1f} when written; the runs below took "
             f"{total:.0f} s of wall time together (each is read back while its case text and the lmesim sources are "
             "unchanged). The case is "
             "`examples/rfw_p265gh.toml` (docs/welding.md): a P265GH tube of 50 / 40 mm, 1000 rpm and 40 MPa for "
             "12 s, forge at 80 MPa, release, cooling until the hottest point is below 100 C.", "",
             "### Node density", "", HEADER]
    lines += [_row(f"{d[0]} x {d[1]} divisions ({dens[d]['nodes']} nodes)", dens[d]) for d in DENSITIES]
    ok_upset, ok_peak = change("upset_mm") < 5.0, change("peak_K") < 5.0
    lines += ["", f"Between the two finest densities the final upset changes by {change('upset_mm'):.1f} % and the "
              f"peak temperature by {change('peak_K'):.1f} % (the issue asks for less than 5 %: "
              f"{'met' if ok_upset and ok_peak else 'NOT met'}).", "",
              "### Penalty coefficient (thesis Table 5.3)", "",
              "The thesis's pure penalty `C E` per node (eq. 4.2, here `2 pi C E` for the whole ring) replaces the "
              "augmented Lagrangian, at 8 x 32 divisions. The thesis reached 10.6-11.0 s of the friction phase "
              "in 1 h 40 min to 10 h 10 min with C = 1, 10, 100 m and a penetration of 5-59 um.", "", HEADER]
    lines += [_row(f"penalty C = {c:g} m", pen[c]) for c in PENALTIES]
    lines += ["", f"Augmented Lagrangian (the default) at the same density: {mid['penetration_um']:.3g} um.", ""]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    return splice_script(__doc__, HEADING, rfw_section, argv)


if __name__ == "__main__":
    from lmesim.app.report import run_script

    run_script(main)
