"""The materials part of ``make validate``: tangents, flow curves, heating, convergence, figures.

Returns a markdown section for ``docs/validation.md``; figures go to ``docs/figures``.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from lmesim.app.examples import examples_dir  # noqa: E402
from lmesim.app.report import run_for_report  # noqa: E402
from lmesim.materials import FlowStress, Material, preset, single_law  # noqa: E402
from lmesim.materials.checks import (  # noqa: E402
    REFERENCE_STEEL,
    probe_state,
    probe_temperature,
    reference_materials,
    tangent_errors,
)
from lmesim.materials.driver import Loading, run_material_point  # noqa: E402
from lmesim.materials.state import ConstitutiveUpdate  # noqa: E402

STEEL = REFERENCE_STEEL
NO_EXPANSION = {**STEEL, "expansion_1_K": 0.0, "modulus_temperature_coefficient_1_K": 0.0}


def _models() -> dict[str, Material]:
    out = reference_materials()
    return {f"{k} (in the 600 C band)" if k.startswith("P265GH") else k: v for k, v in out.items()}


def tangent_table() -> list[str]:
    rows = ["| model | state | dW/dF | F-F | F-T | dW/dT | T-T | symmetry |", "|---|---|---|---|---|---|---|---|"]
    for name, mat in _models().items():
        update = ConstitutiveUpdate(mat)
        for kind in ("elastic", "plastic"):
            rng = np.random.default_rng(11)
            store, F, T = probe_state(update, kind, probe_temperature(name), rng, m=4)
            errs = tangent_errors(update, store, F, T, 1e-3)
            worst = {k: max(e[k] for e in errs) for k in errs[0]}
            rows.append(f"| {name} | {kind} | " + " | ".join(f"{worst[k]:.1e}" for k in
                                                            ("P", "FF", "FT", "dWdT", "TT", "symmetry")) + " |")
    return rows


def flow_curve_table() -> list[str]:
    rows = ["| model | T [K] | plastic steps (p > 0.02) | max abs(tau_Mises / (J_th sigma_y) - 1) | "
            "max abs(sigma_Cauchy / sigma_y - 1) |", "|---|---|---|---|---|"]
    for name, mat in _models().items():
        T0 = probe_temperature(name)
        hist = run_material_point(mat, Loading("uniaxial_strain_rate", "imposed", lambda t, T0=T0: T0,
                                               rate=lambda t: 0.5), 0.6, 1e-3)
        sel = hist["p"] > 0.02
        law = mat.flow.flow_stress(hist["p"][sel], hist["pdot_1_s"][sel], T0)
        dev = np.abs(hist["mises_kirchhoff_Pa"][sel] / hist["thermal_dilatation"][sel] / law - 1.0)
        cauchy = np.abs(hist["stress_xx_Pa"][sel] / law - 1.0)
        rows.append(f"| {name} | {T0:.0f} | {int(sel.sum())} | {dev.max():.2e} | {cauchy.max():.2e} |")
    return rows


def heating_checks() -> dict[str, float]:
    out: dict[str, float] = {}
    s0, H = 300e6, 800e6
    lin = Material("lin", flow=single_law("linear", 1.0, yield_stress_Pa=s0, hardening_modulus_Pa=H), **NO_EXPANSION)
    rho_c = lin.density_kg_m3 * lin.heat_capacity_J_kgK
    hist = run_material_point(lin, Loading("uniaxial_strain_rate", "adiabatic", lambda t: 293.15,
                                           rate=lambda t: 1.0), 0.5, 0.5 / 600)
    p = hist["p"][-1]
    out["closed_form_rise_K"] = (s0 * p + 0.5 * H * p * p) / rho_c
    out["closed_form_sim_K"] = hist["T_K"][-1] - 293.15
    ti = preset("Ti6Al4V_johnson_cook")
    ti = Material("ti", flow=ti.flow, density_kg_m3=ti.density_kg_m3, young_Pa=ti.young_Pa, poisson=ti.poisson,
                  heat_capacity_J_kgK=ti.heat_capacity_J_kgK, conductivity_W_mK=ti.conductivity_W_mK,
                  reference_temperature_K=298.0)
    rho_c_ti = ti.density_kg_m3 * ti.heat_capacity_J_kgK
    hist = run_material_point(ti, Loading("uniaxial_strain_rate", "adiabatic", lambda t: 298.0,
                                          rate=lambda t: 10.0), 0.06, 1e-4)
    k0 = np.flatnonzero(hist["p"] > 0)[0]
    sol = solve_ivp(lambda p, T: ti.flow.flow_stress(p, 10.0, T) / rho_c_ti, (hist["p"][k0], hist["p"][-1]),
                    [hist["T_K"][k0]], rtol=1e-10, atol=1e-10)
    out["ode_rise_K"] = sol.y[0, -1] - 298.0
    out["ode_sim_K"] = hist["T_K"][-1] - 298.0
    rises = []
    for beta in (1.0, 0.6):
        law = single_law("linear", beta, yield_stress_Pa=s0, hardening_modulus_Pa=H)
        h = run_material_point(Material("lin", flow=law, **NO_EXPANSION), Loading(
            "uniaxial_strain_rate", "adiabatic", lambda t: 293.15, rate=lambda t: 1.0), 0.4, 0.4 / 600)
        rises.append(h["T_K"][-1] - 293.15)
    out["stored_ratio"] = rises[1] / rises[0]
    kel = Material("kelvin", flow=single_law("linear", 1.0, yield_stress_Pa=5e9),
                   **{**STEEL, "modulus_temperature_coefficient_1_K": 0.0})
    h = run_material_point(kel, Loading("uniaxial_strain_rate", "adiabatic", lambda t: 293.15,
                                        rate=lambda t: 1e-3), 2.0, 0.1)
    out["kelvin_expected_K"] = -kel.expansion_1_K * 293.15 * h["stress_xx_Pa"][-1] / (
        kel.density_kg_m3 * kel.heat_capacity_J_kgK)
    out["kelvin_sim_K"] = h["T_K"][-1] - 293.15
    # c of the free energy is at constant strain; at constant stress c_s = c + 9 kappa alpha^2 T / rho
    c_s = kel.heat_capacity_J_kgK + 9 * kel.bulk_modulus_Pa * kel.expansion_1_K**2 * 293.15 / kel.density_kg_m3
    out["kelvin_cs_K"] = out["kelvin_expected_K"] * kel.heat_capacity_J_kgK / c_s
    return out


def dt_convergence(figdir: Path) -> tuple[list[str], float, float]:
    mat = _models()["norton_hoff"]

    def final(dt: float) -> tuple[float, float]:
        h = run_material_point(mat, Loading("uniaxial_strain_rate", "adiabatic", lambda t: 450.0,
                                            rate=lambda t: 1.0), 0.2, dt)
        return h["stress_xx_Pa"][-1], h["T_K"][-1]

    ref = final(0.2 / 12800)
    dts = 0.2 / np.array([50, 100, 200, 400, 800])
    errs = np.array([[abs(a - b) for a, b in zip(final(dt), ref, strict=True)] for dt in dts])
    rates = [np.polyfit(np.log(dts), np.log(errs[:, j]), 1)[0] for j in range(2)]
    rows = ["| dt [s] | stress error [Pa] | temperature error [K] |", "|---|---|---|"]
    rows += [f"| {dt:.2e} | {e[0]:.3e} | {e[1]:.3e} |" for dt, e in zip(dts, errs, strict=True)]
    fig, ax = plt.subplots(figsize=(5.5, 4), constrained_layout=True)
    ax.loglog(dts, errs[:, 0] / abs(ref[0]), "o-", label=f"stress (rate {rates[0]:.2f})")
    ax.loglog(dts, errs[:, 1] / (ref[1] - 450.0), "s-", label=f"temperature rise (rate {rates[1]:.2f})")
    ax.loglog(dts, dts / dts[0] * errs[0, 0] / abs(ref[0]), "k--", lw=0.8, label="slope 1")
    ax.set_xlabel("dt [s]")
    ax.set_ylabel("relative error at strain 0.2")
    ax.set_title("Norton-Hoff, adiabatic tension at 1 /s")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.savefig(figdir / "materials_dt_convergence.png", dpi=120)
    plt.close(fig)
    return rows, rates[0], rates[1]


def _history(run_dir: Path) -> np.ndarray:
    return np.genfromtxt(run_dir / "history.csv", delimiter=",", names=True, deletechars="")


def figures(out: Path, figdir: Path) -> dict[str, float]:
    """Run the shipped material-point examples and draw figures 2.1-2.3 and the P265GH blend."""
    timings = {}
    runs = {}
    for name in ("energy_split_power_law", "energy_split_johnson_cook", "norton_hoff_p265gh",
                 "p265gh_johnson_cook_blend"):
        t0 = time.perf_counter()
        run_for_report(examples_dir() / f"{name}.toml", out / name, progress=False)
        timings[name] = time.perf_counter() - t0
        runs[name] = _history(out / name)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    for col, (name, title) in enumerate((("energy_split_power_law", "figure 2.1: power law (mild steel)"),
                                         ("energy_split_johnson_cook", "figure 2.3: Johnson-Cook (Ti-6Al-4V)"))):
        h = runs[name]
        for variant, style in (("dissipated", "-"), ("stored", "--")):
            axes[0, col].plot(h[f"strain:{variant}"], h[f"stress_xx_Pa:{variant}"] / 1e6, style, label=variant)
            axes[1, col].plot(h[f"strain:{variant}"], h[f"T_K:{variant}"], style, label=variant)
        axes[0, col].set_title(title)
        axes[0, col].set_ylabel("Cauchy stress [MPa]")
        axes[1, col].set_ylabel("temperature [K]")
        for ax in axes[:, col]:
            ax.set_xlabel("true strain [-]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle("Adiabatic tension: fully dissipated vs maximally stored plastic work")
    fig.savefig(figdir / "materials_energy_split.png", dpi=120)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    h = runs["norton_hoff_p265gh"]
    for v in ("300C", "500C", "700C", "900C"):
        axes[0].plot(h[f"strain:{v}"], h[f"stress_xx_Pa:{v}"] / 1e6, label=v)
    axes[0].set_title("figure 2.2: Norton-Hoff P265GH (Table 5.1), 1 /s")
    h = runs["p265gh_johnson_cook_blend"]
    for v in ("500C", "590C", "600C", "610C", "700C"):
        axes[1].plot(h[f"strain:{v}"], h[f"stress_xx_Pa:{v}"] / 1e6, label=v)
    axes[1].set_title("Johnson-Cook P265GH (Table 5.2), 1 /s")
    for ax in axes:
        ax.set_xlabel("true strain [-]")
        ax.set_ylabel("Cauchy stress [MPa]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.savefig(figdir / "materials_p265gh_curves.png", dpi=120)
    plt.close(fig)
    jc = preset("P265GH_johnson_cook")
    nh = preset("P265GH_norton_hoff")
    T = np.linspace(293.15, 1500.0, 600)
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    ax.plot(T - 273.15, jc.flow.flow_stress(0.1, 1.0, T) / 1e6, "-", lw=2, label="JC, blended")
    for k, d in enumerate(jc.flow.domains):
        ax.plot(T - 273.15, FlowStress((d,)).flow_stress(0.1, 1.0, T) / 1e6, ":", label=f"JC domain {k + 1} alone")
    ax.plot(T - 273.15, nh.flow.flow_stress(0.1, 1.0, T) / 1e6, "-", lw=2, label="NH, blended")
    ax.axvspan(580, 620, color="0.85", label="blend band")
    ax.set_xlabel("temperature [C]")
    ax.set_ylabel("flow stress at p = 0.1, 1 /s [MPa]")
    ax.set_title("P265GH flow stress across the 600 C phase change")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(figdir / "materials_p265gh_blend.png", dpi=120)
    plt.close(fig)
    for label, law in (("jc", jc), ("nh", nh)):
        for k, d in enumerate(law.flow.domains):
            timings[f"{label}_domain{k + 1}_at_600C"] = float(FlowStress((d,)).flow_stress(0.1, 1.0, 873.15))
    timings["jc_at_590C"] = float(jc.flow.flow_stress(0.1, 1.0, 863.15))
    timings["jc_at_610C"] = float(jc.flow.flow_stress(0.1, 1.0, 883.15))
    return timings


def materials_section(out: Path, figdir: Path) -> str:
    """Run every materials check and return the markdown section."""
    tangents = tangent_table()
    flow = flow_curve_table()
    heat = heating_checks()
    dt_rows, rate_s, rate_t = dt_convergence(figdir)
    timings = figures(out, figdir)
    pct = lambda a, b: 100.0 * abs(a / b - 1.0)  # noqa: E731
    return MATERIALS_TEMPLATE.format(
        tangents="\n".join(tangents), flow="\n".join(flow),
        cf_sim=heat["closed_form_sim_K"], cf=heat["closed_form_rise_K"],
        cf_err=pct(heat["closed_form_sim_K"], heat["closed_form_rise_K"]),
        ode_sim=heat["ode_sim_K"], ode=heat["ode_rise_K"], ode_err=pct(heat["ode_sim_K"], heat["ode_rise_K"]),
        ratio=heat["stored_ratio"], kel_sim=heat["kelvin_sim_K"], kel=heat["kelvin_expected_K"],
        kel_err=pct(heat["kelvin_sim_K"], heat["kelvin_expected_K"]), kel_cs=heat["kelvin_cs_K"],
        kel_cs_err=pct(heat["kelvin_sim_K"], heat["kelvin_cs_K"]), dt="\n".join(dt_rows), rate_s=rate_s,
        rate_t=rate_t, t_split=timings["energy_split_power_law"], t_nh=timings["norton_hoff_p265gh"],
        jc590=timings["jc_at_590C"] / 1e6, jc610=timings["jc_at_610C"] / 1e6,
        jc1=timings["jc_domain1_at_600C"] / 1e6, jc2=timings["jc_domain2_at_600C"] / 1e6,
        nh1=timings["nh_domain1_at_600C"] / 1e6, nh2=timings["nh_domain2_at_600C"] / 1e6)


MATERIALS_TEMPLATE = """## Materials: the variational constitutive update (chapter 2)

The update, its laws and presets are described in `docs/materials.md`. All checks
below are also asserted, in reduced form, in `tests/materials/`.

### Consistent tangents against central differences

Worst relative error (max norm) over 4 random points per row, dt = 1e-3 s; "plastic":
a previous plastic state (random F^p, p in [0.02, 0.4]) and a 3 % random trial F;
"elastic": a virgin point and a 5e-5 trial strain. Steps: 1e-7 on F, 1e-3 K on T. The
P265GH rows sit inside the 580-620 C blend band. Requirement: < 1e-6; symmetry to
round-off.

{tangents}

Norton-Hoff has no elastic domain: its "elastic" row is a tiny viscous flow.

### Flow curves in uniaxial tension

Isothermal tension at 0.5 /s to a true strain of 0.6 in 600 steps, against sigma_y(p, pdot, T)
of the law at the point's own plastic rate, once p > 0.02. The laws are true-stress laws:
their energies are per thermally dilated volume (scaled by J_th = exp(3 alpha (T - T_r) / s)
to the reference volume), so they bound tau / J_th; the Cauchy stress differs from that by
the elastic dilatation J / J_th, about exp(tr sigma / (3 kappa)), only: 0.1 % at 300-500 MPa,
0.5 % at the 2-3 GPa that the Norton-Hoff sets reach at 450 K and 1 /s. Requirement: < 0.5 %.

{flow}

The remaining deviation is the one-step lag of the hardening inside the rate term (and of
the temperature inside the dissipated part), first order in dt.

### Adiabatic heating and the thermoelastic effect

- Fully dissipative linear hardening (300 MPa + 800 MPa p), no softening, no expansion, 1 /s
  to strain 0.5: temperature rise **{cf_sim:.3f} K** against the closed form
  (sigma0 p + H p^2 / 2) / (rho c) = {cf:.3f} K: **{cf_err:.3f} %** (requirement 1 %).
- Ti-6Al-4V Johnson-Cook with thermal softening, 10 /s to strain 0.6: rise **{ode_sim:.2f} K**
  against the ODE rho c dT/dp = sigma_y(p, pdot, T) = {ode:.2f} K: **{ode_err:.3f} %**.
- Stored fraction: dissipated fraction 0.6 against 1 (same law): heating ratio
  **{ratio:.5f}** (expected 0.6).
- Kelvin effect, adiabatic elastic tension to strain 2e-3 (alpha 1.2e-5 /K): dT =
  **{kel_sim:.5f} K** against -alpha T0 tr(sigma) / (rho c) = {kel:.5f} K: **{kel_err:.2f} %**
  (requirement 2 %). The difference is physical: c in the free energy is the heat capacity
  at constant strain, and the uniaxial test runs at constant lateral stress, whose heat
  capacity is c + 9 kappa alpha^2 T0 / rho (1.6 % larger for steel). With it the formula
  gives {kel_cs:.5f} K: **{kel_cs_err:.3f} %**.

### Time-step convergence of the update

Norton-Hoff (rate exponent 0.12), adiabatic tension at 1 /s to strain 0.2; errors at the
end against dt = 1.56e-5 s:

{dt}

![dt convergence](figures/materials_dt_convergence.png)

Fitted orders: **{rate_s:.2f}** (stress) and **{rate_t:.2f}** (temperature): first order, as
backward Euler with the lagged hardening and temperature of the rate term should be.

### Figures 2.1-2.3 and the P265GH laws

![energy split](figures/materials_energy_split.png)

`examples/energy_split_power_law.toml` and `examples/energy_split_johnson_cook.toml`
(each {t_split:.1f} s or less for both variants): the stress curves coincide, the
temperature does not. Thermal softening is off in both, as the thesis's figures imply;
with it on, the fully dissipated run heats more and softens more.

![P265GH flow curves](figures/materials_p265gh_curves.png)

`examples/norton_hoff_p265gh.toml` ({t_nh:.1f} s) and
`examples/p265gh_johnson_cook_blend.toml`. Read as formulation notes section 3 says,
Table 5.1's Norton-Hoff set gives flow stresses above 1 GPa at 1 /s (its reference rate is
1e-3 /s and its hardening factor (1 + p/p0)^n with p0 = 2e-4 is large), and it is not
monotonic in temperature across 600 C. Table 5.2's Johnson-Cook set, which the thesis used
for its RFW runs, gives 250-500 MPa between 500 and 700 C.

![P265GH blend](figures/materials_p265gh_blend.png)

At p = 0.1 and 1 /s the raw domains disagree at 600 C: {jc1:.0f} against {jc2:.0f} MPa for
Johnson-Cook, {nh1:.0f} against {nh2:.0f} MPa for Norton-Hoff. The blend makes the law continuous
and C2 in T: the JC flow stress goes from {jc590:.0f} MPa at 590 C to {jc610:.0f} MPa at 610 C.
Above 600 C the second JC domain softens steeply (m = 0.36: T*^m has an unbounded slope at
its T0 = 600 C).
"""
