"""Independent checks: the constitutive core against formulas typed from their sources.

Every expected value here is typed from the thesis (Foca 2015, chapter 2 and Tables 4.3,
5.1, 5.2), the formulation notes, or the original papers (Johnson & Cook 1983, Zerilli &
Armstrong 1987, Lesuer 2000), never computed by an lmesim helper: a wrong modulus or a
wrong law in the library cannot agree with them by construction. (The other material
tests check the code against itself: tangents against its own energy, laws against their
own integrals.) ``docs/materials.md`` ("Mutation checks") lists the mutations these
tests were shown to catch.
"""

import math

import numpy as np
import pytest

from lmesim.core.fields import FieldStore
from lmesim.materials import ConstitutiveUpdate, Material, preset, single_law
from lmesim.materials.driver import Loading, run_material_point

# --- thermo-elastic constants typed here (not taken from checks.REFERENCE_STEEL)
E, NU = 210e9, 0.3
RHO, C_P = 7800.0, 460.0
ALPHA = 1.2e-5
T_R = 293.15
LAMBDA = E * NU / ((1 + NU) * (1 - 2 * NU))  # Lame's first parameter
MU = E / (2 * (1 + NU))  # shear modulus
KAPPA = E / (3 * (1 - 2 * NU))  # bulk modulus
ELASTIC_LAW = single_law("linear", 1.0, yield_stress_Pa=5e9)  # never yields in these tests


def _material(expansion=ALPHA, c_e=0.0, law=ELASTIC_LAW, name="independent"):
    return Material(name, density_kg_m3=RHO, young_Pa=E, poisson=NU, heat_capacity_J_kgK=C_P,
                    conductivity_W_mK=40.0, flow=law, expansion_1_K=expansion, reference_temperature_K=T_R,
                    modulus_temperature_coefficient_1_K=c_e)


def _evaluate(material, F, T, dt=1e-3):
    F = np.asarray(F, dtype=float).reshape(-1, 3, 3)
    update = ConstitutiveUpdate(material)
    store = FieldStore(F.shape[0])
    update.init_state(store, T_R)
    res = update.evaluate(store, F, np.full(F.shape[0], float(T)), dt)
    assert np.all(res.status == 0)
    return res


# ------------------------------------------------------------------------------------------ elasticity

def test_small_strain_tangent_at_identity_is_the_isotropic_tensor_from_E_and_nu():
    """At F = I, T = T_r the first elasticity tensor is lambda d_iJ d_kL + mu (d_ik d_JL + d_iL d_Jk)."""
    res = _evaluate(_material(c_e=3e-4), np.eye(3), T_R)
    d = np.eye(3)
    iso = (LAMBDA * np.einsum("ij,kl->ijkl", d, d)
           + MU * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)))
    np.testing.assert_allclose(res.A[0], iso, rtol=0, atol=1e-12 * E)
    assert np.abs(res.P[0]).max() < 1e-6  # stress-free reference state
    # d2W/dFdT = -3 kappa alpha I (stress-temperature modulus) and d2W/dT2 = -rho0 c / T
    np.testing.assert_allclose(res.dPdT[0], -3 * KAPPA * ALPHA * d, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(res.d2WdT2[0], -RHO * C_P / T_R, rtol=1e-12)


def test_heated_at_fixed_shape_the_pressure_is_three_kappa_alpha_dT():
    res = _evaluate(_material(), np.eye(3), T_R + 25.0)
    np.testing.assert_allclose(np.diag(res.P[0]), -3 * KAPPA * ALPHA * 25.0, rtol=1e-12)


@pytest.mark.parametrize("J", [0.97, 0.995, 1.004, 1.03])
def test_bulk_response_is_kappa_from_E_and_nu(J):
    """Hencky: a dilatation F = J^(1/3) I gives the Kirchhoff pressure -kappa ln J, exactly."""
    j = J ** (1 / 3)
    res = _evaluate(_material(), j * np.eye(3), T_R)
    tau = res.P[0] @ (j * np.eye(3)).T  # tau = P F^T
    np.testing.assert_allclose(tau, KAPPA * math.log(J) * np.eye(3), rtol=1e-11, atol=1e-6)


@pytest.mark.parametrize("stretch", [0.993, 1.001, 1.006])
def test_isochoric_stretch_gives_twice_mu(stretch):
    """F = diag(l, 1/l, 1): tau_xx - tau_yy = 4 mu ln l and no pressure (Hencky, exact)."""
    F = np.diag([stretch, 1 / stretch, 1.0])
    tau = _evaluate(_material(), F, T_R).P[0] @ F.T
    np.testing.assert_allclose(tau[0, 0] - tau[1, 1], 4 * MU * math.log(stretch), rtol=1e-11)
    assert abs(np.trace(tau)) < 1e-9 * MU * abs(math.log(stretch))


def test_small_simple_shear_stress_is_mu_gamma():
    gamma = 1e-5
    F = np.eye(3)
    F[0, 1] = gamma
    sigma = _evaluate(_material(), F, T_R).cauchy(F[None])[0]
    np.testing.assert_allclose(sigma[0, 1], MU * gamma, rtol=1e-8)


@pytest.mark.parametrize(("T", "c_e"), [(T_R, 0.0), (T_R, 3e-4), (T_R + 100.0, 3e-4)])
def test_uniaxial_elastic_slope_is_young_modulus(T, c_e):
    """Uniaxial stress in the driver: tau_xx = E(T) e_xx and e_yy = -nu e_xx exactly in log strain
    (measured from the free thermal expansion), with E(T) = E (1 - c_E (T - T_r))."""
    mat = _material(c_e=c_e)
    hist = run_material_point(mat, Loading("uniaxial_strain_rate", "imposed", lambda t: T, rate=lambda t: 1e-3),
                              1.0, 0.1)
    assert hist.status == "completed" and hist["p"][-1] == 0.0
    e = hist["strain"][1:]
    J = (hist["F_xx"] * hist["F_yy"] * hist["F_zz"])[1:]
    E_T = E * (1 - c_e * (T - T_R))
    np.testing.assert_allclose(hist["stress_xx_Pa"][1:] * J / e, E_T, rtol=1e-9)
    lateral = np.log(hist["F_yy"][1:] / hist["F_yy"][0])
    np.testing.assert_allclose(lateral / e, -NU, rtol=1e-9)


# ---------------------------------------------------------------------------------- flow-stress laws
# Each law typed from its source; (p, pdot, T) points chosen so that every term matters.

POWER = dict(sigma1_Pa=250e6, b=50.0, n=4.0, sigma_sat_Pa=150e6, d=20.0, sigma_v_Pa=60e6,
             reference_strain_rate_1_s=2.0, m=5.0, omega1_1_K=1e-3, omega_sat_1_K=8e-4, omega_v_1_K=5e-4,
             reference_temperature_K=293.15)
NORTON = dict(A_Pa=401e6, B_K=242.0, m=0.12, n=0.10, reference_strain_rate_1_s=0.001, p0=0.0002)
JC = dict(A_Pa=330e6, B_Pa=280e6, n=0.38, C=0.05, reference_strain_rate_1_s=0.05, reference_temperature_K=293.15,
          melting_temperature_K=1773.15, m=1.4)
ZA = dict(A_Pa=100e6, B_Pa=300e6, n=0.5, C1_Pa=500e6, C2_Pa=200e6, C3_1_K=2e-3, C4_1_K=1e-4,
          reference_strain_rate_1_s=1.0)
LINEAR = dict(yield_stress_Pa=400e6, hardening_modulus_Pa=1e9, omega_1_K=5e-4, reference_temperature_K=293.15)
PARAMS = {"power_law": POWER, "norton_hoff": NORTON, "johnson_cook": JC, "zerilli_armstrong": ZA, "linear": LINEAR}


def power_law_stress(p, pdot, T):
    """Eqs 2.70-2.71: s1(T) (1 + B p)^(1/n) + s^_1(T) (1 - exp(-D p)) + s_v(T) (pdot/pdot0)^(1/m),
    each s(T) = s(T0) [1 - omega (T - T0)] (floored at zero)."""
    dT = T - 293.15
    s1 = max(0.0, 250e6 * (1 - 1e-3 * dT))
    ssat = max(0.0, 150e6 * (1 - 8e-4 * dT))
    sv = max(0.0, 60e6 * (1 - 5e-4 * dT))
    return s1 * (1 + 50.0 * p) ** (1 / 4.0) + ssat * (1 - math.exp(-20.0 * p)) + sv * (pdot / 2.0) ** (1 / 5.0)


def norton_hoff_stress(p, pdot, T):
    """Eq. 2.74 as formulation notes section 3 reads it: A exp(B/T) (pdot/pdot0)^m (1 + p/p0)^n."""
    return 401e6 * math.exp(242.0 / T) * (pdot / 0.001) ** 0.12 * (1 + p / 0.0002) ** 0.10


def johnson_cook_stress(p, pdot, T):
    """Johnson & Cook (1983): (A + B p^n)(1 + C ln(pdot/pdot0))(1 - T*^m), rate factor floored at 1."""
    Ts = min(max((T - 293.15) / (1773.15 - 293.15), 0.0), 1.0)
    rate = 1 + 0.05 * math.log(pdot / 0.05) if pdot > 0.05 else 1.0
    return (330e6 + 280e6 * p ** 0.38) * rate * (1 - Ts ** 1.4)


def zerilli_armstrong_stress(p, pdot, T):
    """Eq. 2.80 (Zerilli & Armstrong 1987, bcc + fcc terms): A + B p^n + (C1 + C2 sqrt p) exp(-C3 T) pdot^(C4 T)."""
    return 100e6 + 300e6 * p ** 0.5 + (500e6 + 200e6 * math.sqrt(p)) * math.exp(-2e-3 * T) * pdot ** (1e-4 * T)


def linear_stress(p, pdot, T):
    """Linear hardening with linear softening: (s0 + H p) max(0, 1 - omega (T - T0))."""
    return (400e6 + 1e9 * p) * max(0.0, 1 - 5e-4 * (T - 293.15))


TYPED = {"power_law": power_law_stress, "norton_hoff": norton_hoff_stress, "johnson_cook": johnson_cook_stress,
         "zerilli_armstrong": zerilli_armstrong_stress, "linear": linear_stress}
POINTS = {
    "power_law": [(0.0, 0.0, 293.15), (0.05, 0.3, 450.0), (0.3, 20.0, 600.0), (1.0, 2e3, 350.0)],
    "norton_hoff": [(0.0, 1e-3, 500.0), (0.01, 0.3, 450.0), (0.4, 50.0, 900.0)],
    # below T0 (no softening), T* = 0.2, T* = 0.7, above Tm; rates below and above pdot0
    "johnson_cook": [(0.0, 1e-3, 250.0), (0.05, 0.01, 589.15), (0.3, 20.0, 1329.15), (0.5, 5.0, 1800.0)],
    "zerilli_armstrong": [(0.0, 1e-3, 300.0), (0.04, 0.5, 450.0), (0.6, 3e3, 800.0)],
    # T = 2793.15 K: the softening factor is floored at zero
    "linear": [(0.0, 0.0, 293.15), (0.1, 5.0, 600.0), (0.8, 0.0, 2793.15)],
}


@pytest.mark.parametrize("model", list(TYPED))
def test_flow_stress_laws_against_their_sources(model):
    law = single_law(model, **PARAMS[model])
    for p, pdot, T in POINTS[model]:
        np.testing.assert_allclose(law.flow_stress(p, pdot, T), TYPED[model](p, pdot, T), rtol=1e-12,
                                   err_msg=f"{model} at p={p}, pdot={pdot}, T={T}")


def test_power_law_split_matches_eqs_2_72_2_73():
    """W^p = (1 - beta) [n/(n+1) s1/B ((1 + Bp)^(1/n+1) - 1) + s^_1 (p + (exp(-Dp) - 1)/D)] (eq. 2.72 with
    W^p(0) = 0) and psi* = beta sigma_0 pdot + m/(m+1) s_v pdot (pdot/pdot0)^(1/m) (eq. 2.73; the printed
    exponent 1/m + 1 on the last factor is a typo: d psi*/d pdot must give eq. 2.70)."""
    beta = 0.7
    law = single_law("power_law", beta, **POWER)
    for p, pdot, T in POINTS["power_law"][1:]:
        dT = T - 293.15
        s1, ssat, sv = 250e6 * (1 - 1e-3 * dT), 150e6 * (1 - 8e-4 * dT), 60e6 * (1 - 5e-4 * dT)
        integral = (4 / 5 * s1 / 50 * ((1 + 50 * p) ** (1 / 4 + 1) - 1) + ssat * (p + (math.exp(-20 * p) - 1) / 20))
        sigma0 = s1 * (1 + 50 * p) ** 0.25 + ssat * (1 - math.exp(-20 * p))
        W = law.stored_energy(p, T)
        np.testing.assert_allclose(W[0], (1 - beta) * integral, rtol=1e-12)
        np.testing.assert_allclose(W[1], (1 - beta) * sigma0, rtol=1e-12)
        psi = law.dissipation_potential(pdot, p, T)
        np.testing.assert_allclose(psi[0], beta * sigma0 * pdot + 5 / 6 * sv * pdot * (pdot / 2.0) ** (1 / 5),
                                   rtol=1e-12)


def test_johnson_cook_split_matches_eqs_2_78_2_79():
    """Standard-form exponents: W^p = (1-beta)(A p + B p^(n+1)/(n+1))(1 - T*^m) and
    psi* = [beta (A + B p^n) pdot + (A + B p^n) C pdot0 (x ln x - x + 1)] (1 - T*^m), x = pdot/pdot0 > 1."""
    beta = 0.6
    law = single_law("johnson_cook", beta, **JC)
    p, pdot, T = 0.3, 20.0, 1329.15
    h = 1 - ((T - 293.15) / 1480.0) ** 1.4
    x = pdot / 0.05
    np.testing.assert_allclose(law.stored_energy(p, T)[0],
                               (1 - beta) * (330e6 * p + 280e6 * p ** 1.38 / 1.38) * h, rtol=1e-12)
    g = 330e6 + 280e6 * p ** 0.38
    np.testing.assert_allclose(law.dissipation_potential(pdot, p, T)[0],
                               (beta * g * pdot + g * 0.05 * 0.05 * (x * math.log(x) - x + 1)) * h, rtol=1e-12)


def test_zerilli_armstrong_and_norton_hoff_potentials_match_eqs_2_81_2_82_2_75():
    beta = 0.7
    za = single_law("zerilli_armstrong", beta, **ZA)
    p, pdot, T = 0.04, 0.5, 450.0
    np.testing.assert_allclose(za.stored_energy(p, T)[0], (1 - beta) * (100e6 * p + 300e6 * p ** 1.5 / 1.5),
                               rtol=1e-12)
    c = 1e-4 * T
    np.testing.assert_allclose(za.dissipation_potential(pdot, p, T)[0],
                               beta * (100e6 + 300e6 * p ** 0.5) * pdot
                               + (500e6 + 200e6 * math.sqrt(p)) * math.exp(-2e-3 * T) / (c + 1) * pdot ** (c + 1),
                               rtol=1e-12)
    nh = single_law("norton_hoff", **NORTON)
    p, pdot, T = 0.01, 0.3, 450.0
    assert nh.stored_energy(p, T)[0] == 0.0  # purely dissipative
    K = 401e6 * math.exp(242.0 / T) * (1 + p / 0.0002) ** 0.10
    np.testing.assert_allclose(nh.dissipation_potential(pdot, p, T)[0],
                               K * 0.001 / 1.12 * (pdot / 0.001) ** 1.12, rtol=1e-12)


@pytest.mark.parametrize("model", list(TYPED))
def test_uniaxial_tension_through_the_update_follows_the_typed_law(model):
    """The same laws through the constitutive update (its own code path: frozen terms, return map):
    the Kirchhoff Mises stress of an imposed-temperature tension test is sigma_y(p, pdot, T)."""
    T0, rate = 450.0, 0.5
    law = single_law(model, 0.7 if model != "norton_hoff" else 1.0, **PARAMS[model])
    mat = _material(expansion=0.0, law=law)
    hist = run_material_point(mat, Loading("uniaxial_strain_rate", "imposed", lambda t: T0, rate=lambda t: rate),
                              0.3 / rate, 0.3 / rate / 600)
    assert hist.status == "completed", hist.message
    plastic = np.flatnonzero(hist["p"] > 0.02)
    assert plastic.size > 300
    expected = np.array([TYPED[model](hist["p"][k], hist["pdot_1_s"][k], T0) for k in plastic])
    err = np.abs(hist["mises_kirchhoff_Pa"][plastic] / expected - 1.0).max()
    assert err < 5e-3, f"{model}: largest deviation from the typed law {err:.2e}"


# ------------------------------------------------------------------------------------ shipped presets

def _thermo_elastic(mat, E_, nu, rho, c, k, alpha):
    assert (mat.young_Pa, mat.poisson, mat.density_kg_m3) == (E_, nu, rho)
    assert (mat.heat_capacity_J_kgK, mat.conductivity_W_mK, mat.expansion_1_K) == (c, k, alpha)


@pytest.mark.parametrize("name", ["P265GH_johnson_cook", "P265GH_norton_hoff", "P265GH_table_4_3"])
def test_p265gh_thermo_elastic_constants_are_table_4_3(name):
    """Table 4.3: E 200 GPa, nu 0.29, k 52 W/(m K), c 470 J/(kg K), alpha 1e-5 /K; density 7850 (notes 3)."""
    _thermo_elastic(preset(name), 200e9, 0.29, 7850.0, 470.0, 52.0, 1e-5)


def test_p265gh_johnson_cook_is_table_5_2():
    """Table 5.2 as printed: [A + B p^(1/n)][1 + C ln(pdot/pdot0)][1 - ((T - T0)/(Tm - T0))^(1/m)], T in C."""
    mat = preset("P265GH_johnson_cook")
    assert mat.flow.transitions_K == (600 + 273.15,)
    low, high = mat.flow.domains

    def table(p, pdot, T_K, A, B, n, C, m, T0_C):
        T_C = T_K - 273.15
        return ((A + B * p ** (1 / n)) * (1 + C * math.log(max(pdot / 0.05, 1.0)))
                * (1 - ((T_C - T0_C) / (1500 - T0_C)) ** (1 / m))) * 1e6

    for p, pdot in ((0.02, 0.01), (0.2, 1.0), (0.8, 40.0)):
        # low domain (< 600 C) at 427 C, outside the blend band
        np.testing.assert_allclose(mat.flow.flow_stress(p, pdot, 700.0),
                                   table(p, pdot, 700.0, 330, 280, 2.632, 0.0, 0.714, 300), rtol=1e-12)
        np.testing.assert_allclose(low.flow_stress(p, pdot, 700.0),
                                   table(p, pdot, 700.0, 330, 280, 2.632, 0.0, 0.714, 300), rtol=1e-12)
        # high domain (>= 600 C) at 927 C
        np.testing.assert_allclose(mat.flow.flow_stress(p, pdot, 1200.0),
                                   table(p, pdot, 1200.0, 125, 200, 10, 0.18, 2.778, 600), rtol=1e-12)
        np.testing.assert_allclose(high.flow_stress(p, pdot, 1200.0),
                                   table(p, pdot, 1200.0, 125, 200, 10, 0.18, 2.778, 600), rtol=1e-12)


def test_p265gh_norton_hoff_is_table_5_1():
    """Table 5.1 read as formulation notes section 3: A exp(B/T) (pdot/pdot0)^m (1 + p/p0)^n, T in K."""
    mat = preset("P265GH_norton_hoff")
    assert mat.flow.transitions_K == (600 + 273.15,)
    for p, pdot in ((0.0, 1e-3), (0.05, 0.5), (1.0, 20.0)):
        np.testing.assert_allclose(mat.flow.flow_stress(p, pdot, 700.0),
                                   401e6 * math.exp(242 / 700.0) * (pdot / 0.001) ** 0.02 * (1 + p / 0.0002) ** 0.10,
                                   rtol=1e-12)
        np.testing.assert_allclose(mat.flow.flow_stress(p, pdot, 1200.0),
                                   3.2e6 * math.exp(4430 / 1200.0) * (pdot / 0.001) ** 0.14 * (1 + p / 0.0002) ** 0.09,
                                   rtol=1e-12)


def test_p265gh_convection_test_is_table_4_3():
    """Table 4.3: initial yield 360 MPa, hardening 280 MPa, pdot0 0.05 /s, rate coefficient 0.05, fully dissipative."""
    mat = preset("P265GH_table_4_3")
    assert [d.dissipated_fraction for d in mat.flow.domains] == [1.0]
    for p, pdot, T in ((0.0, 0.05, 293.15), (0.1, 1.0, 600.0), (0.5, 10.0, 1200.0)):
        np.testing.assert_allclose(mat.flow.flow_stress(p, pdot, T),
                                   (360e6 + 280e6 * p) * (1 + 0.05 * math.log(pdot / 0.05)), rtol=1e-12)


def test_copper_taylor_bar_is_formulation_notes_section_4():
    """E 117 GPa, nu 0.35, 8930 kg/m^3, yield 400 MPa, linear hardening 100 MPa; beta 0.9 (Taylor-Quinney)."""
    mat = preset("copper_taylor_bar")
    assert (mat.young_Pa, mat.poisson, mat.density_kg_m3) == (117e9, 0.35, 8930.0)
    assert [d.dissipated_fraction for d in mat.flow.domains] == [0.9]
    for p in (0.0, 0.3, 2.0):
        np.testing.assert_allclose(mat.flow.flow_stress(p, 1e3, 600.0), 400e6 + 100e6 * p, rtol=1e-12)


def test_ti6al4v_is_the_lesuer_set():
    """Lesuer (2000): A 1098 MPa, B 1092 MPa, n 0.93, C 0.014, m 1.1, T_room 298 K, Tm 1878 K, pdot0 1 /s."""
    mat = preset("Ti6Al4V_johnson_cook")
    assert (mat.young_Pa, mat.poisson, mat.density_kg_m3) == (113.8e9, 0.342, 4430.0)
    for p, pdot, T in ((0.0, 1.0, 298.0), (0.1, 100.0, 700.0), (0.6, 1e4, 1500.0)):
        Ts = (T - 298.0) / (1878.0 - 298.0)
        np.testing.assert_allclose(mat.flow.flow_stress(p, pdot, T),
                                   (1098e6 + 1092e6 * p ** 0.93) * (1 + 0.014 * math.log(pdot)) * (1 - Ts ** 1.1),
                                   rtol=1e-12)
