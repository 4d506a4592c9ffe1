"""The contact part of ``make validate`` (issue 15): thesis section 4.3 and upsetting through contact.

* The Taylor bar on a rigid wall through contact (``examples/taylor_bar_contact.toml``):
  penalty C = 1 m and 10 m, and the augmented Lagrangian, against the fixed-wall bar at the
  same gamma (1.8) and the shipped one (gamma 1.0); the gap and force histories of the
  impact-face nodes (figures 4.12-4.14).
* ``examples/upsetting_contact_phases.toml``: contact force against platen force.

``python -m lmesim.app.validate_contact [--out DIR] [--report docs/validation.md]`` runs this
part alone and replaces its section in the report (``make validate`` writes it with the rest).
"""

from __future__ import annotations

import csv
import hashlib
import logging
import re
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lmesim.app.examples import examples_dir  # noqa: E402
from lmesim.app.report import report_arguments, run_for_report, splice_section  # noqa: E402

log = logging.getLogger(__name__)

#: the runs of the section: label -> (example, overrides)
TAYLOR_RUNS = {
    "penalty C = 1 m": ("taylor_bar_contact", {"contact": {"penalty_C_m": 1.0}}),
    "penalty C = 10 m": ("taylor_bar_contact", None),
    "augmented Lagrangian": ("taylor_bar_contact", {"contact": {"method": "augmented_lagrangian",
                                                                "penetration_tol_m": 1e-9}}),
    "fixed wall, gamma 1.8": ("taylor_bar", {"basis": {"gamma": 1.8}}),
    "penalty C = 10 m, gamma 1.0": ("taylor_bar_contact", {"basis": {"gamma": 1.0}}),
    "fixed wall, gamma 1.0 (taylor_bar)": ("taylor_bar", None),
}

HEADING = "## Contact (thesis section 4.3, issue 15)"


def _contact_case(example: str, overrides: dict | None, tmp: Path) -> Path:
    """The example's file, with the contact_plane keys in ``overrides["contact"]`` replaced (the
    [[bc]] array cannot be overridden by section)."""
    text = (examples_dir() / f"{example}.toml").read_text()
    for key, value in ((overrides or {}).get("contact") or {}).items():
        literal = f'"{value}"' if isinstance(value, str) else repr(value)
        text, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {literal}", text)
        if not n:
            text = text.replace('type = "contact_plane"', f'type = "contact_plane"\n{key} = {literal}')
    path = tmp / f"{example}_{hashlib.sha1(text.encode()).hexdigest()[:8]}.toml"
    path.write_text(text)
    return path


def _history(run_dir: Path) -> dict[str, np.ndarray]:
    with open(run_dir / "history.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def taylor_runs(out: Path) -> dict[str, dict[str, Any]]:
    found = {}
    out.mkdir(parents=True, exist_ok=True)
    for label, (example, overrides) in TAYLOR_RUNS.items():
        run_dir = out / re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")
        path = _contact_case(example, overrides, out)
        sections = {k: v for k, v in (overrides or {}).items() if k != "contact"} or None
        log.info("contact: %s", label)
        summary = run_for_report(path, run_dir, sections, progress=False)
        found[label] = {"summary": summary, "metrics": summary.get("metrics", {}), "history": _history(run_dir)}
    return found


def _gap_figure(found: dict[str, dict[str, Any]], path: Path) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    for col, label in enumerate(("penalty C = 1 m", "penalty C = 10 m")):
        h = found[label]["history"]
        t = h["time_s"] * 1e6
        nodes = sorted({int(k.rsplit(":", 1)[1]) for k in h if k.startswith("contact_gap_m:wall:")})
        for j in nodes:
            axes[0, col].plot(t, h[f"contact_gap_m:wall:{j}"] * 1e6, lw=1, label=f"node {j}")
            axes[1, col].plot(t, h[f"contact_force_N:wall:{j}"] / (2 * np.pi) / 1e3, lw=1)
        axes[0, col].set_title(f"{label}: face nodes (0 = axis)")
        axes[0, col].set_ylabel("gap [um]")
        axes[1, col].set_ylabel("force per radian [kN]")
        axes[1, col].set_xlabel("t [us]")
        axes[0, col].set_xlim(0, 20)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _through_contact(label: str) -> bool:
    """A Taylor run through contact (not a fixed wall)."""
    return not label.startswith("fixed wall")


def contact_section(out: Path, figdir: Path) -> str:
    """The report section on contact (runs everything it quotes)."""
    out = out / "contact"
    found = taylor_runs(out)
    _gap_figure(found, figdir / "taylor_contact_gaps.png")
    rows = ["| run | final length, mm | mushroom radius, mm | vs the fixed wall at the same gamma | vs the shipped "
            "fixed-wall bar (taylor_bar, gamma 1.0) | energy residual | largest penetration, m | mean penetration "
            "after 40 us, m | steps | wall s |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    shipped = found["fixed wall, gamma 1.0 (taylor_bar)"]["metrics"]
    same_gamma, shipped_dev = [], []
    for label, f in found.items():
        m, h, s = f["metrics"], f["history"], f["summary"]
        fixed = found["fixed wall, gamma 1.0 (taylor_bar)" if "gamma 1.0" in label else "fixed wall, gamma 1.8"][
            "metrics"]
        late = h["time_s"] > 40e-6
        pen = h.get("penetration_m:wall")
        dl = m["final_length_mm"] / fixed["final_length_mm"] - 1
        dr = m["mushroom_radius_mm"] / fixed["mushroom_radius_mm"] - 1
        sl = m["final_length_mm"] / shipped["final_length_mm"] - 1
        sr = m["mushroom_radius_mm"] / shipped["mushroom_radius_mm"] - 1
        if _through_contact(label):
            same_gamma.append(dr)
            if "gamma 1.0" not in label:
                shipped_dev.append((abs(sl), abs(sr)))
        rows.append(f"| {label} | {m['final_length_mm']:.3f} | {m['mushroom_radius_mm']:.3f} | {100 * dl:+.2f} % / "
                    f"{100 * dr:+.2f} % | {100 * sl:+.2f} % / {100 * sr:+.2f} % | "
                    f"{100 * m['energy_relative_residual']:.2f} % | "
                    + (f"{m['max_penetration_m']:.2g} | {pen[late].mean():.2g}" if pen is not None else "- | -")
                    + f" | {s.get('steps')} | {s.get('wall_time_s', 0):.0f} |")
    up = run_for_report(examples_dir() / "upsetting_contact_phases.toml", out / "upsetting_contact_phases",
                        progress=False)
    h = _history(out / "upsetting_contact_phases")
    sel = h["time_s"] > 0
    platen = h["platen_force_N:ram"][sel]
    balance = np.abs(h["contact_force_N:anvil"][sel] + platen) / np.abs(platen)
    return CONTACT_TEMPLATE.format(
        heading=HEADING, table="\n".join(rows), balance=balance.max(),
        radius_low=100 * min(same_gamma), radius_high=100 * max(same_gamma),
        ship_l=100 * max(d[0] for d in shipped_dev), ship_r=100 * max(d[1] for d in shipped_dev),
        up_steps=up.get("steps"), up_energy=100 * up["metrics"]["energy_relative_residual"],
        up_pen=up["metrics"]["max_penetration_m"], up_u=1e3 * up["metrics"]["platen_u_m:ram"])


CONTACT_TEMPLATE = """{heading}

`examples/taylor_bar_contact.toml`: the Taylor bar hits the plane z = 0 through a
`contact_plane` on its impact face instead of fixed axial displacements, with the thesis's
section 4.3 settings (gamma 1.8, one material point per triangle, 5 x 50 divisions). The
candidates' normal motion carries no mass (docs/cases.md, `contact_plane`).

{table}

![Taylor bar through contact: gaps and forces of the impact-face nodes](figures/taylor_contact_gaps.png)

Against the shipped fixed-wall bar (`examples/taylor_bar.toml`, the comparison of issue 15) the
contact runs at gamma 1.8 are within {ship_l:.2f} % on the final length and {ship_r:.2f} % on the
mushroom radius. At the same gamma the mushroom radius through contact is
{radius_low:.1f}-{radius_high:.1f} % larger than with the face held in z: the fixed wall glues the
face and pulls on it (tensile support forces on face nodes in most steps), the unilateral contact
lets the axis and the rim lift off (docs/coupled-validation.md). The references of Table 4.2 are unilateral walls.

`examples/upsetting_contact_phases.toml` (quasi-static, a force ramp to 40 kN, then the
platen held): the contact force equals the platen force to {balance:.1e} (relative) at
every converged step; {up_steps} steps, energy residual {up_energy:.2f} %, largest
penetration {up_pen:.2g} m (augmented Lagrangian), upset {up_u:.4f} mm.
"""


def main(argv: list[str] | None = None) -> int:
    out, report, figdir = report_arguments(__doc__, argv)
    section = contact_section(out, figdir)
    splice_section(report, HEADING, section)
    log.info("wrote %s", report)
    return 0


if __name__ == "__main__":
    from lmesim.app.report import run_script

    run_script(main)
