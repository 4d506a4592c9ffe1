"""Homogeneous material-point driver: one point under a strain-rate or stress path.

The deformation gradient is diagonal for the uniaxial paths (``F = diag(l1, l2, l3)``,
lateral faces traction-free) and ``F = diag(l1, l2, l3) + gamma l2_0 e1 (x) e2`` for simple
shear, whose normal stretches are free so that the Cauchy normal stresses vanish (no
constrained thermal expansion). The
temperature is either imposed (a history) or adiabatic: then it is one more unknown,
found from the stationarity ``dW_n/dT = 0`` of the incremental potential, i.e. the local
entropy balance ``rho0 T_n (eta - eta_n) = dissipated energy`` with no conduction. The
free components (and T) are found by Newton with the consistent tangent, whose
mechanical-thermal Jacobian is the (symmetric, indefinite) Hessian of ``W_n``.

With classic Taylor-Quinney heating (``Material.heating = "taylor_quinney"``) the heat
source ``H = beta_TQ tau_Mises dp`` is not part of ``W_n``: the adiabatic equation is
``rho0 T_n (eta - eta_n) = H`` (without thermo-elastic coupling, ``rho0 c T_n
log(T / T_n) = H``, i.e. ``rho0 c dT = beta_TQ tau_Mises dp`` to first order), solved
implicitly in the step with ``H`` at the current iterate; its derivatives, which break the
symmetry of the Jacobian, are taken by finite differences.

Units: s, K, Pa, J/m^3 (per reference volume).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from lmesim.core.errors import SolverError
from lmesim.core.fields import FieldStore
from lmesim.materials.material import Material
from lmesim.materials.state import ConstitutiveError, ConstitutiveUpdate

log = logging.getLogger(__name__)

PATHS = ("uniaxial_strain_rate", "uniaxial_stress", "simple_shear")
TEMPERATURE_MODES = ("imposed", "adiabatic")

#: History quantities, in column order (documented in docs/outputs.md).
QUANTITIES = ("strain", "F_xx", "F_yy", "F_zz", "F_xy", "stress_xx_Pa", "stress_yy_Pa", "stress_zz_Pa",
              "stress_xy_Pa", "mises_Pa", "mises_kirchhoff_Pa", "thermal_dilatation", "p", "pdot_1_s", "T_K",
              "flow_stress_Pa",
              "dissipated_J_m3", "stored_J_m3", "plastic_work_J_m3", "entropy_J_m3K")


class DriverError(SolverError):
    """The driver's Newton iteration failed; the message names the time and step."""


@dataclass(frozen=True)
class Loading:
    """A homogeneous load path.

    Parameters
    ----------
    path : "uniaxial_strain_rate" (true axial strain rate), "uniaxial_stress"
        (axial Cauchy stress history), "simple_shear" (shear rate)
    rate : (t) -> 1/s, the axial true strain rate or the shear rate
    stress : (t) -> Pa, the axial Cauchy stress (uniaxial_stress)
    temperature_mode : "imposed" or "adiabatic"
    temperature : (t) -> K; imposed history, or the initial value (adiabatic)
    """

    path: str
    temperature_mode: str
    temperature: Callable[[float], float]
    rate: Callable[[float], float] | None = None
    stress: Callable[[float], float] | None = None


@dataclass
class History:
    """Recorded states: ``time_s`` (n,) and ``values[q]`` (n,) for every q in QUANTITIES."""

    time_s: np.ndarray
    values: dict[str, np.ndarray]
    status: str = "completed"
    message: str = ""

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]


def iterate_material_point(material: Material, loading: Loading, end_s: float, dt_s: float,
                           max_iterations: int = 30) -> Iterator[tuple[float, dict[str, float]]]:
    """Drive one material point from t = 0 to ``end_s`` in steps of ``dt_s``, one step at a time.

    Yields ``(t, row)`` for the initial state and after each step, ``row`` holding every
    quantity of :data:`QUANTITIES`, so that a caller can write each step as it comes.

    Raises
    ------
    DriverError
        when a step fails (no Newton convergence, update failure); the message names the
        step and the time. The rows yielded before stay valid.
    """
    update = ConstitutiveUpdate(material)
    store = FieldStore(1)
    T = float(loading.temperature(0.0))
    update.init_state(store, T)
    times = step_times(end_s, dt_s)
    # start stress-free: free thermal expansion from T_r to the initial temperature
    free_expansion = Loading("uniaxial_stress", "imposed", lambda _t: T, stress=lambda _t: 0.0)
    try:
        F0, _, _, res0 = _solve_step(update, store, free_expansion, np.eye(3), T, 0.0, 0.0, dt_s, max_iterations,
                                     None)
    except (DriverError, ConstitutiveError) as exc:
        raise DriverError(f"initial state (free thermal expansion from T_r to {T:.6g} K): {exc}") from None
    update.commit(store, F0[None], np.array([T]), res0)
    F = F0.copy()
    strain = 0.0
    yield 0.0, _row(update, store, F, T, 0.0, 0.0, 0.0, None, material)
    plastic_work = 0.0
    for step in range(1, len(times)):
        t, dt = times[step], times[step] - times[step - 1]
        try:
            F, T, strain, res = _solve_step(update, store, loading, F, T, strain, t, dt, max_iterations, F0)
        except (DriverError, ConstitutiveError) as exc:
            raise DriverError(f"step {step}, t = {t:.6g} s: {exc} (kept {step - 1} steps)") from None
        plastic_work += float(res.plastic_work[0])
        update.commit(store, F[None], np.array([T]), res)
        yield float(t), _row(update, store, F, T, strain, float(res.dp[0]) / dt, plastic_work, res, material)


def step_times(end_s: float, dt_s: float) -> np.ndarray:
    """The time grid of a material-point run: constant steps ``dt_s``, the last one landing on ``end_s``."""
    n_steps = max(1, int(np.ceil(end_s / dt_s - 1e-9)))
    times = np.linspace(0.0, n_steps * dt_s, n_steps + 1)
    times[-1] = end_s
    return times


def run_material_point(material: Material, loading: Loading, end_s: float, dt_s: float,
                       max_iterations: int = 30) -> History:
    """Drive one material point from t = 0 to ``end_s`` in steps of ``dt_s`` (all steps at once).

    A failure (no Newton convergence, update failure) stops the run and returns the
    history so far with ``status = "failed"`` and a message naming the time.
    """
    rows, t_done = [], []
    status, message = "completed", ""
    try:
        for t, row in iterate_material_point(material, loading, end_s, dt_s, max_iterations):
            t_done.append(t)
            rows.append(row)
    except DriverError as exc:
        status, message = "failed", str(exc)
        log.warning(message)
    return history_of(t_done, rows, status, message)


def history_of(times: list[float], rows: list[dict[str, float]], status: str = "completed",
               message: str = "") -> History:
    """A :class:`History` from recorded ``(t, row)`` pairs."""
    values = {q: np.array([r[q] for r in rows]) for q in QUANTITIES}
    return History(np.array(times), values, status, message)


def _controls(path: str, target: float) -> list[tuple[int, float]]:
    """(free diagonal component i of F, Cauchy target for sigma_ii) of a path."""
    if path == "uniaxial_strain_rate":
        return [(1, 0.0), (2, 0.0)]
    if path == "uniaxial_stress":
        return [(0, target), (1, 0.0), (2, 0.0)]
    return [(0, 0.0), (1, 0.0), (2, 0.0)]  # simple shear with free normal stretches


def _solve_step(update, store, loading, F_prev, T_prev, strain_prev, t, dt, max_iterations, F0):
    """One step: Newton on the free diagonal stretches (and T when adiabatic).

    The free stretches make the Cauchy normal stresses reach their targets; the Jacobian
    is the consistent one, from dP/dF, dP/dT and d2W/dT2. F0 is the stress-free initial
    state; strains are measured from it.
    """
    path = loading.path
    F = F_prev.copy()
    strain = strain_prev
    if path == "uniaxial_strain_rate":
        strain = strain_prev + loading.rate(t) * dt
        F[0, 0] = F0[0, 0] * np.exp(strain)
    elif path == "simple_shear":
        strain = strain_prev + loading.rate(t) * dt
        F[0, 1] = F0[1, 1] * strain
    target = loading.stress(t) if path == "uniaxial_stress" else 0.0
    controls = _controls(path, target)
    adiabatic = loading.temperature_mode == "adiabatic"
    T = T_prev if adiabatic else float(loading.temperature(t))
    nm = len(controls)
    n = nm + (1 if adiabatic else 0)
    tol = 1e-12 * update.material.shear_modulus_Pa + 1e-10 * abs(target)
    r = np.zeros(n)
    for _it in range(max_iterations + 1):
        res = update.evaluate(store, F[None], np.array([T]), dt)
        if res.status[0] != 0:
            raise DriverError(f"constitutive update failed (status {int(res.status[0])})")
        if path == "uniaxial_stress":
            strain = float(np.log(F[0, 0] / (F0[0, 0] if F0 is not None else 1.0)))
        P, A, dPdT = res.P[0], res.A[0], res.dPdT[0]
        detF = float(np.linalg.det(F))
        Finv = np.linalg.inv(F)
        sigma = P @ F.T / detF
        Jac = np.zeros((n, n))
        for a, (i, goal) in enumerate(controls):
            r[a] = sigma[i, i] - goal
            for b, (k, _) in enumerate(controls):
                # d sigma_ii / dF_kk = (A_imkk F_im + P_ik delta_ik) / J - sigma_ii (F^-1)_kk
                Jac[a, b] = (A[i, :, k, k] @ F[i, :] + (P[i, k] if i == k else 0.0)) / detF \
                    - sigma[i, i] * Finv[k, k]
            if adiabatic:
                Jac[a, n - 1] = dPdT[i, :] @ F[i, :] / detF
                Jac[n - 1, a] = dPdT[i, i]
        if adiabatic:
            r[n - 1] = res.dWdT[0]
            Jac[n - 1, n - 1] = res.d2WdT2[0]
            if update.explicit_heating:  # classic Taylor-Quinney: + H / T_n, H not in the potential
                r[n - 1] += res.heat_source[0] / T_prev
                _add_heat_jacobian(update, store, F, T, dt, controls, res.heat_source[0] / T_prev, T_prev, Jac)
        mech_ok = np.all(np.abs(r[:nm]) <= tol)
        therm_ok = not adiabatic or abs(r[n - 1]) <= 1e-10 * max(abs(res.d2WdT2[0]) * T, 1.0)
        if mech_ok and therm_ok:
            return F, T, strain, res
        try:
            delta = np.linalg.solve(Jac, -r)
        except np.linalg.LinAlgError:
            raise DriverError("singular Jacobian") from None
        for a, (i, _) in enumerate(controls):
            F[i, i] += delta[a]
        if adiabatic:
            T += delta[n - 1]
    raise DriverError(f"Newton did not converge in {max_iterations} iterations (residual {np.abs(r).max():.3e})")


def _add_heat_jacobian(update, store, F, T, dt, controls, h0, T_n, Jac) -> None:
    """Add d(H / T_n)/d(free stretches, T) to the thermal row of Jac (forward differences).

    Only the convergence rate depends on these derivatives: the residual is exact.
    """
    n = Jac.shape[0]
    hF, hT = 1e-8, 1e-6 * T
    for b, (k, _) in enumerate(controls):
        Fh = F.copy()
        Fh[k, k] += hF
        Jac[n - 1, b] += (update.evaluate(store, Fh[None], np.array([T]), dt).heat_source[0] / T_n - h0) / hF
    Jac[n - 1, n - 1] += (update.evaluate(store, F[None], np.array([T + hT]), dt).heat_source[0] / T_n - h0) / hT


def _row(update, store, F, T, strain, pdot, plastic_work, res, material) -> dict[str, float]:
    J = float(np.linalg.det(F))
    if res is None:  # initial state: the stress of the committed state
        res = update.evaluate(store, F[None], np.array([T]), 1.0)
    sigma = res.cauchy(F[None])[0]
    dev = sigma - np.trace(sigma) / 3.0 * np.eye(3)
    mises = float(np.sqrt(1.5 * np.sum(dev * dev)))
    p = float(store["p"][0])
    flow = float(material.flow.flow_stress(p, pdot, T))
    heat = float(store["dissipation"][0])
    # classic Taylor-Quinney: the cold work (1 - beta_TQ) of the plastic work is the stored part
    stored = plastic_work - heat if material.explicit_heating else float(material.flow.stored_energy(p, T)[0])
    return {"strain": strain, "F_xx": F[0, 0], "F_yy": F[1, 1], "F_zz": F[2, 2], "F_xy": F[0, 1],
            "stress_xx_Pa": sigma[0, 0], "stress_yy_Pa": sigma[1, 1], "stress_zz_Pa": sigma[2, 2],
            "stress_xy_Pa": sigma[0, 1], "mises_Pa": mises, "mises_kirchhoff_Pa": mises * J,
            "thermal_dilatation": float(material.thermal_dilatation(T)), "p": p,
            "pdot_1_s": pdot, "T_K": T, "flow_stress_Pa": flow, "dissipated_J_m3": heat,
            "stored_J_m3": stored, "plastic_work_J_m3": plastic_work, "entropy_J_m3K": float(store["rho_eta"][0])}
