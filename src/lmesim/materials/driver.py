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

Newton is globalised by a backtracking line search on the scaled residual norm (each
residual divided by its convergence tolerance), as the coupled solver's is. A plain Newton
is not enough: the adiabatic residual ``dW_n/dT`` is S-shaped wherever the stored energy's
temperature factor bends sharply. Johnson-Cook's ``1 - T*^m`` has an unbounded curvature
at its reference temperature for ``m < 2`` (C2 only through the quintic below ``T* =
JC_ONSET``, whose curvature peaks at about 6 times the law's own at the band's edge): with
10 % stored energy and the P265GH low domain (``m = 1.4``, ``T0 = 573.15 K``) the slope of
``dW_n/dT`` goes from -6.4e3 to -2.4e4 and back to -5e3 J/(m^3 K^2) within 1.2 K above T0.
Full Newton steps from either side of that band overshoot to the other, and the iteration
settles on a 2-cycle (572.37 K <-> 574.04 K, residual 1.1e4) that never converges: the
shipped ``p265gh_adiabatic_shear`` case stopped at step 340 with A = 327 or 333 MPa. Halving
the step until the scaled norm decreases breaks the cycle (3 to 5 iterations there).

Each step of the output grid (``dt_s``) is taken in one sub-step when it can be; a
sub-step whose Newton fails is rejected (nothing is committed) and retried with its size
times :attr:`DriverControl.cut`, down to :attr:`DriverControl.dt_min_s`; after an easy
sub-step the size grows by :attr:`DriverControl.growth`, never beyond ``dt_s``, and the
sub-steps always land on the output times (as the coupled stepper of
:mod:`lmesim.solvers.adaptive` does). Only a failure at the smallest sub-step stops a run.

Units: s, K, Pa, J/m^3 (per reference volume).
"""

from __future__ import annotations

import logging
import math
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
    """Recorded states: ``time_s`` (n,) and ``values[q]`` (n,) for every q in QUANTITIES.

    ``substeps`` and ``cuts`` count the sub-steps taken and the rejected (cut) attempts
    over the recorded steps (``substeps == len(time_s) - 1`` when no step was cut).
    """

    time_s: np.ndarray
    values: dict[str, np.ndarray]
    status: str = "completed"
    message: str = ""
    substeps: int = 0
    cuts: int = 0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]


@dataclass(frozen=True)
class DriverControl:
    """How the driver cuts and regrows its sub-steps.

    Parameters
    ----------
    dt_min_s : smallest sub-step, s; a sub-step that fails at this size stops the run
        (None: the output step ``dt_s`` / 1024)
    cut : factor applied to the size of a failed sub-step, in (0, 1)
    growth : factor applied to the size after an easy sub-step, > 1 (never beyond ``dt_s``)
    easy_iterations : a sub-step converged in at most this many Newton iterations, without
        a cut, is easy
    max_iterations : Newton iterations per attempt, >= 1
    """

    dt_min_s: float | None = None
    cut: float = 0.5
    growth: float = 1.5
    easy_iterations: int = 5
    max_iterations: int = 30

    def __post_init__(self) -> None:
        def bad(x: object) -> bool:
            return isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x)

        if self.dt_min_s is not None and (bad(self.dt_min_s) or self.dt_min_s <= 0.0):
            raise ValueError(f"dt_min_s = {self.dt_min_s!r} must be a finite number > 0")
        if bad(self.cut) or not 0.0 < self.cut < 1.0:
            raise ValueError(f"cut = {self.cut!r} must be a number in (0, 1)")
        if bad(self.growth) or self.growth <= 1.0:
            raise ValueError(f"growth = {self.growth!r} must be a finite number > 1")
        for name in ("easy_iterations", "max_iterations"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} = {v!r} must be an integer >= 1")

    def smallest(self, dt_s: float) -> float:
        """The smallest sub-step (s) for output steps of ``dt_s``."""
        return self.dt_min_s if self.dt_min_s is not None else dt_s / 1024.0


def iterate_material_point(material: Material, loading: Loading, end_s: float, dt_s: float,
                           max_iterations: int = 30, control: DriverControl | None = None,
                           ) -> Iterator[tuple[float, dict[str, float]]]:
    """Drive one material point from t = 0 to ``end_s``, yielding at every output time.

    The output times are :func:`step_times` (``dt_s`` apart, the last landing on ``end_s``);
    each interval is taken in one or more sub-steps (``control``, a :class:`DriverControl`;
    default: cuts by 1/2 down to ``dt_s / 1024``, Newton in ``max_iterations``, which a given
    ``control`` overrides with its own). Yields ``(t, row)`` for the
    initial state and after each output step, ``row`` holding every quantity of
    :data:`QUANTITIES` (``pdot_1_s``: the rate of the last sub-step) plus ``substeps`` and
    ``cuts``, the sub-steps and the rejected attempts of that output step.

    Raises
    ------
    DriverError
        when a sub-step fails at the smallest size (no Newton convergence, update failure);
        the message names the output step, the time and the sub-step. The rows yielded
        before stay valid.
    """
    control = control or DriverControl(max_iterations=max_iterations)
    update = ConstitutiveUpdate(material)
    store = FieldStore(1)
    T = float(loading.temperature(0.0))
    update.init_state(store, T)
    times = step_times(end_s, dt_s)
    dt_min = control.smallest(dt_s)
    # start stress-free: free thermal expansion from T_r to the initial temperature
    free_expansion = Loading("uniaxial_stress", "imposed", lambda _t: T, stress=lambda _t: 0.0)
    try:
        F0, _, _, res0, _ = _solve_step(update, store, free_expansion, np.eye(3), T, 0.0, 0.0, dt_s,
                                        control.max_iterations, None)
    except (DriverError, ConstitutiveError) as exc:
        raise DriverError(f"initial state (free thermal expansion from T_r to {T:.6g} K): {exc}") from None
    update.commit(store, F0[None], np.array([T]), res0)
    F = F0.copy()
    strain = 0.0
    yield 0.0, {**_row(update, store, F, T, 0.0, 0.0, 0.0, None, material), "substeps": 0.0, "cuts": 0.0}
    plastic_work = 0.0
    size = dt_s  # the controller's sub-step size, carried from one output step to the next
    for step in range(1, len(times)):
        t, t_end = float(times[step - 1]), float(times[step])
        substeps = cuts = 0
        while t < t_end:
            remaining = t_end - t
            sub = min(size, remaining)
            if remaining - sub < 1e-3 * sub:  # no sliver before the output time
                sub = remaining
            tries = 0
            while True:
                t_next = t_end if sub == remaining else t + sub
                try:
                    F_new, T_new, strain_new, res, iterations = _solve_step(
                        update, store, loading, F, T, strain, t_next, t_next - t, control.max_iterations, F0)
                    break
                except (DriverError, ConstitutiveError) as exc:
                    if sub <= dt_min * (1.0 + 1e-9):
                        raise DriverError(
                            f"step {step}, t = {t:.6g} s: {exc} (sub-step dt = {sub:.3g} s, the smallest, after "
                            f"{cuts + tries} cut(s) in this step; kept {step - 1} steps)") from None
                    tries += 1
                    new = max(dt_min, sub * control.cut)
                    log.info("step %d, t = %.6g s: %s; cutting the sub-step %.3g -> %.3g s", step, t, exc, sub, new)
                    sub = new
            dt = t_next - t
            plastic_work += float(res.plastic_work[0])
            update.commit(store, F_new[None], np.array([T_new]), res)
            F, T, strain, t = F_new, T_new, strain_new, t_next
            substeps += 1
            cuts += tries
            if tries:
                size = sub
            elif iterations <= control.easy_iterations:
                size = min(dt_s, size * control.growth)
        row = _row(update, store, F, T, strain, float(res.dp[0]) / dt, plastic_work, res, material)
        yield t_end, {**row, "substeps": float(substeps), "cuts": float(cuts)}


def step_times(end_s: float, dt_s: float) -> np.ndarray:
    """The output times of a material-point run: ``dt_s`` apart, the last one landing on ``end_s``."""
    n_steps = max(1, int(np.ceil(end_s / dt_s - 1e-9)))
    times = np.linspace(0.0, n_steps * dt_s, n_steps + 1)
    times[-1] = end_s
    return times


def run_material_point(material: Material, loading: Loading, end_s: float, dt_s: float,
                       max_iterations: int = 30, control: DriverControl | None = None) -> History:
    """Drive one material point from t = 0 to ``end_s`` with output steps ``dt_s`` (all steps at once).

    ``control`` sets the sub-stepping (:class:`DriverControl`). A failure at the smallest
    sub-step stops the run and returns the history so far with ``status = "failed"`` and a
    message naming the time.
    """
    rows, t_done = [], []
    status, message = "completed", ""
    try:
        for t, row in iterate_material_point(material, loading, end_s, dt_s, max_iterations, control):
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
    substeps = int(sum(r.get("substeps", 0.0) for r in rows))
    cuts = int(sum(r.get("cuts", 0.0) for r in rows))
    return History(np.array(times), values, status, message, substeps, cuts)


def _controls(path: str, target: float) -> list[tuple[int, float]]:
    """(free diagonal component i of F, Cauchy target for sigma_ii) of a path."""
    if path == "uniaxial_strain_rate":
        return [(1, 0.0), (2, 0.0)]
    if path == "uniaxial_stress":
        return [(0, target), (1, 0.0), (2, 0.0)]
    return [(0, 0.0), (1, 0.0), (2, 0.0)]  # simple shear with free normal stretches


#: Halvings of a Newton increment before the line search takes its best trial.
LINE_SEARCH_CUTS = 8


@dataclass
class _Iterate:
    """One trial point of a step's Newton: the unknowns, F, T, the update and the residual."""

    x: np.ndarray
    F: np.ndarray
    T: float
    res: object
    r: np.ndarray
    merit: float


def _solve_step(update, store, loading, F_prev, T_prev, strain_prev, t, dt, max_iterations, F0):
    """One step: Newton with a line search on the free diagonal stretches (and T when adiabatic).

    The free stretches make the Cauchy normal stresses reach their targets; the Jacobian
    is the consistent one, from dP/dF, dP/dT and d2W/dT2. F0 is the stress-free initial
    state; strains are measured from it. Converged when every mechanical residual is
    within ``1e-12 G + 1e-10 |target|`` (Pa) and the thermal one within ``1e-10 max(|d2W/dT2|
    T, 1)``; the line search halves the increment (at most :data:`LINE_SEARCH_CUTS` times)
    until the Euclidean norm of the residuals divided by those tolerances (the thermal one
    taken at the step's first iterate) decreases, and takes the best trial when none does.

    Returns (F, T, strain, update result, Newton iterations).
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
    scale = [tol] * n
    rows = [i for i, _ in controls]

    def trial(x: np.ndarray) -> _Iterate | None:
        """The iterate at unknowns x, or None where it is inadmissible (the update refuses it)."""
        xs = x.tolist()
        if not (all(map(math.isfinite, xs)) and all(0.0 < v < 1e3 for v in xs[:nm])):
            return None  # a stretch of 1000 in one step is a diverging iterate, not a state
        Fx = F.copy()
        Fx[rows, rows] = x[:nm]
        Tx = xs[n - 1] if adiabatic else T
        res = update.evaluate(store, Fx[None], np.array([Tx]), dt)
        if res.status[0] != 0:
            return None
        # F is upper triangular (diagonal, plus F_xy in shear): det F and the normal Cauchy stresses
        sigma = ((res.P[0] * Fx).sum(axis=1) / (Fx[0, 0] * Fx[1, 1] * Fx[2, 2])).tolist()
        r = [sigma[i] - goal for i, goal in controls]
        if adiabatic:
            heat = res.heat_source[0] / T_prev if update.explicit_heating else 0.0  # classic TQ: + H / T_n
            r.append(float(res.dWdT[0] + heat))
        merit = math.sqrt(sum((v / sc) ** 2 for v, sc in zip(r, scale, strict=True)))
        return _Iterate(x, Fx, Tx, res, np.array(r), merit if math.isfinite(merit) else math.inf)

    x0 = np.array([F[i, i] for i, _ in controls] + ([T] if adiabatic else []))
    cur = trial(x0)
    if cur is None:
        res = update.evaluate(store, F[None], np.array([T]), dt)
        raise DriverError(f"constitutive update failed (status {int(res.status[0])})")
    if adiabatic:  # the thermal scale of the merit, fixed for the step at its first iterate
        scale[n - 1] = 1e-10 * max(abs(float(cur.res.d2WdT2[0])) * T, 1.0)
        cur.merit = math.sqrt(sum((v / sc) ** 2 for v, sc in zip(cur.r.tolist(), scale, strict=True)))
    for it in range(max_iterations + 1):
        res = cur.res
        mech_ok = float(np.abs(cur.r[:nm]).max()) <= tol
        therm_ok = not adiabatic or abs(cur.r[n - 1]) <= 1e-10 * max(abs(res.d2WdT2[0]) * cur.T, 1.0)
        if mech_ok and therm_ok:
            if path == "uniaxial_stress":
                strain = float(np.log(cur.F[0, 0] / (F0[0, 0] if F0 is not None else 1.0)))
            return cur.F, cur.T, strain, res, it
        if not math.isfinite(cur.merit):
            raise DriverError("the residual is not finite")
        if it == max_iterations:
            break
        try:
            delta = np.linalg.solve(_jacobian(update, store, cur, rows, adiabatic, T_prev, dt), -cur.r)
        except np.linalg.LinAlgError:
            raise DriverError("singular Jacobian") from None
        if not np.isfinite(delta).all():
            raise DriverError("singular Jacobian")
        cur = _line_search(trial, cur, delta)
    raise DriverError(f"Newton did not converge in {max_iterations} iterations (residual {np.abs(cur.r).max():.3e})")


def _line_search(trial, cur: _Iterate, delta: np.ndarray) -> _Iterate:
    """Backtrack from the full Newton step until the merit decreases (Armijo, 1e-4)."""
    step, best = 1.0, None
    for _ in range(LINE_SEARCH_CUTS + 1):
        cand = trial(cur.x + step * delta)
        if cand is not None and np.isfinite(cand.merit):
            if cand.merit <= (1.0 - 1e-4 * step) * cur.merit:
                return cand
            if best is None or cand.merit < best.merit:
                best = cand
        step *= 0.5
    if best is None:
        raise DriverError("no admissible point along the Newton direction (the update fails at every trial)")
    return best


def _jacobian(update, store, cur: _Iterate, rows: list[int], adiabatic: bool, T_prev: float,
              dt: float) -> np.ndarray:
    """The consistent Jacobian of the step's residuals at an iterate: d sigma_ii / d F_kk (i, k in
    ``rows``, the free stretches), and the T row and column when adiabatic.

    ``d sigma_ii / dF_kk = (A_imkk F_im + P_ik delta_ik) / J - sigma_ii (F^-1)_kk``, with F upper
    triangular (``(F^-1)_kk = 1 / F_kk``, ``J = F_xx F_yy F_zz``). Plain floats: the system has
    at most 4 unknowns, where numpy's per-call cost would dominate.
    """
    F, res = cur.F.tolist(), cur.res
    P, A, dPdT = res.P[0].tolist(), res.A[0].tolist(), res.dPdT[0].tolist()
    detF = F[0][0] * F[1][1] * F[2][2]
    nm = len(rows)
    n = nm + (1 if adiabatic else 0)
    Jac = np.zeros((n, n))
    for a, i in enumerate(rows):
        Fi, Ai = F[i], A[i]
        sigma_ii = (P[i][0] * Fi[0] + P[i][1] * Fi[1] + P[i][2] * Fi[2]) / detF
        for b, k in enumerate(rows):
            dsig = Ai[0][k][k] * Fi[0] + Ai[1][k][k] * Fi[1] + Ai[2][k][k] * Fi[2]
            Jac[a, b] = (dsig + (P[i][k] if i == k else 0.0)) / detF - sigma_ii / F[k][k]
        if adiabatic:
            Jac[a, n - 1] = (dPdT[i][0] * Fi[0] + dPdT[i][1] * Fi[1] + dPdT[i][2] * Fi[2]) / detF
            Jac[n - 1, a] = dPdT[i][i]
    if adiabatic:
        Jac[n - 1, n - 1] = res.d2WdT2[0]
        if update.explicit_heating:
            _add_heat_jacobian(update, store, cur.F, cur.T, dt, rows, res.heat_source[0] / T_prev, T_prev, Jac)
    return Jac


def _add_heat_jacobian(update, store, F, T, dt, rows, h0, T_n, Jac) -> None:
    """Add d(H / T_n)/d(free stretches, T) to the thermal row of Jac (forward differences).

    Only the convergence rate depends on these derivatives: the residual is exact.
    """
    n = Jac.shape[0]
    hF, hT = 1e-8, 1e-6 * T
    for b, k in enumerate(rows):
        Fh = F.copy()
        Fh[k, k] += hF
        Jac[n - 1, b] += (update.evaluate(store, Fh[None], np.array([T]), dt).heat_source[0] / T_n - h0) / hF
    Jac[n - 1, n - 1] += (update.evaluate(store, F[None], np.array([T + hT]), dt).heat_source[0] / T_n - h0) / hT


def _row(update, store, F, T, strain, pdot, plastic_work, res, material) -> dict[str, float]:
    """One history row (:data:`QUANTITIES`) of the committed state."""
    J = float(F[0, 0] * F[1, 1] * F[2, 2])  # F upper triangular
    if res is None:  # initial state: the stress of the committed state
        res = update.evaluate(store, F[None], np.array([T]), 1.0)
    sigma = res.P[0] @ F.T / J
    dev = sigma - np.trace(sigma) / 3.0 * np.eye(3)
    mises = float(np.sqrt(1.5 * np.sum(dev * dev)))
    p = float(store["p"][0])
    flow = float(material.flow.flow_stress(p, pdot, T))
    heat = float(store["dissipation"][0])
    if material.explicit_heating:  # classic Taylor-Quinney: the cold work (1 - beta_TQ) is the stored part
        stored = plastic_work - heat
    else:
        stored = float(material.flow.stored_energy(p, T)[0])
    return {"strain": strain, "F_xx": F[0, 0], "F_yy": F[1, 1], "F_zz": F[2, 2], "F_xy": F[0, 1],
            "stress_xx_Pa": sigma[0, 0], "stress_yy_Pa": sigma[1, 1], "stress_zz_Pa": sigma[2, 2],
            "stress_xy_Pa": sigma[0, 1], "mises_Pa": mises, "mises_kirchhoff_Pa": mises * J,
            "thermal_dilatation": float(material.thermal_dilatation(T)), "p": p,
            "pdot_1_s": pdot, "T_K": T, "flow_stress_Pa": flow, "dissipated_J_m3": heat,
            "stored_J_m3": stored, "plastic_work_J_m3": plastic_work, "entropy_J_m3K": float(store["rho_eta"][0])}
