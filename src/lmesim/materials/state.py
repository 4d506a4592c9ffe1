"""Material-point state and the vectorised constitutive update.

The state lives as named fields of a :class:`~lmesim.geometry.material_points.FieldStore`
(the material points of a body, or a bare store for the homogeneous driver):

=================  ===========  ==================================================
field              shape        meaning (SI)
=================  ===========  ==================================================
``Fp``             (m, 3, 3)    plastic deformation gradient F^p (det = 1)
``p``              (m,)         equivalent plastic strain
``rho_eta``        (m,)         entropy per reference volume rho0 eta, J/(m^3 K)
``free_energy``    (m,)         Helmholtz free energy W per reference volume, J/m^3
``F_prev``         (m, 3, 3)    deformation gradient at the start of the step
``T_prev``         (m,)         temperature at the start of the step, K
``dissipation``    (m,)         cumulated heat released by plastic flow, J/m^3 (the
                                dissipated energy with variational heating)
``heat_rate``      (m,)         heat-source rate of the last committed step,
                                ``heat_source / dt``, W/m^3: the lagged explicit source
                                of the next step with Taylor-Quinney heating
``flow_scale``     (m,)         optional: a factor on each point's flow stress for the
                                coming step (absent: 1), set from the step-start state
                                by a term (the torsional shear of a friction weld:
                                :class:`lmesim.physics.friction.FrictionHeat`)
=================  ===========  ==================================================

:meth:`ConstitutiveUpdate.evaluate` returns the incremental energy density and all its
first and second derivatives for trial ``(F, T)`` without touching the state;
:meth:`ConstitutiveUpdate.commit` stores the converged values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lmesim.core.errors import SolverError
from lmesim.core.fields import FieldStore
from lmesim.materials.conduction import ConductionTerms, conduction_terms_at, start_conductivity
from lmesim.materials.material import Material
from lmesim.materials.update import BAD_JACOBIAN, MODULI_VANISH, NOT_CONVERGED, update_many, update_serial

STATE_FIELDS = ("Fp", "p", "rho_eta", "free_energy", "F_prev", "T_prev", "dissipation", "heat_rate")

#: Below this many points the serial kernel is used (thread start-up costs more).
PARALLEL_THRESHOLD = 256


class ConstitutiveError(SolverError):
    """The update failed at some points (non-positive det F or T, or no convergence)."""


@dataclass
class UpdateResult:
    """Incremental energy density W_n(F, T) at m points and its derivatives.

    value (m,) J/m^3; P = dW_n/dF (m, 3, 3) Pa; A = d2W_n/dF2 (m, 3, 3, 3, 3) Pa;
    dPdT = d2W_n/dFdT (m, 3, 3) Pa/K; dWdT (m,) J/(m^3 K); d2WdT2 (m,) J/(m^3 K^2).
    The trial internal state (Fp, p, rho_eta, free_energy), the energy dissipated in
    the step (J/m^3), the Kirchhoff Mises stress (Pa), the plastic increment dp and a
    status per point (0 ok, 1 bad det F or T, 2 return map not converged, 3 moduli vanish)
    come along. With a temperature gradient, ``conduction`` holds the ``-dt chi`` term of the
    pointwise potential (value, gradient, Fourier flux, conduction block): the whole pointwise
    potential is then ``value + conduction.value``.

    Heat of the step (J/m^3 per reference volume, (m,) each):

    ``plastic_work``
        ``tau_Mises dp``, the plastic work of the step (Kirchhoff Mises stress at n+1).
    ``heat_source``
        the heat released by the plastic flow of the step. Variational heating: the
        dissipated energy (``step_dissipation``), already inside ``value`` and ``dWdT``
        (do not add it again). Classic Taylor-Quinney heating
        (``ConstitutiveUpdate.explicit_heating``): ``beta_TQ * plastic_work``, **not** in
        the potential. A coupled solver adds it to the pointwise potential as
        ``+ H (T - T_n) / T_n`` (thermal residual ``+ H / T_n``, the form the variational
        dissipation takes). Taken from the current iterate, ``H`` depends on ``(F, T)`` and
        the tangent loses its symmetry (and needs ``dH/dF``, ``dH/dT``, not provided);
        taken from the last converged step (``store["heat_rate"] * dt``, lagged by one
        step, first order in ``dt``), it is a known source and the tangent stays exact and
        symmetric. The homogeneous driver solves it implicitly (one point, finite-difference
        Jacobian of ``H``).
    """

    value: np.ndarray
    P: np.ndarray
    A: np.ndarray
    dPdT: np.ndarray
    dWdT: np.ndarray
    d2WdT2: np.ndarray
    Fp: np.ndarray
    p: np.ndarray
    rho_eta: np.ndarray
    free_energy: np.ndarray
    step_dissipation: np.ndarray
    mises_kirchhoff: np.ndarray
    dp: np.ndarray
    status: np.ndarray
    plastic_work: np.ndarray
    heat_source: np.ndarray
    conduction: ConductionTerms | None = None
    dt: float = 0.0

    def cauchy(self, F: np.ndarray) -> np.ndarray:
        """Cauchy stress sigma = P F^T / det F, (m, 3, 3) Pa."""
        return np.einsum("miJ,mkJ->mik", self.P, F) / np.linalg.det(F)[:, None, None]


class ConstitutiveUpdate:
    """Vectorised variational update of one material (see :mod:`lmesim.materials.update`)."""

    def __init__(self, material: Material):
        self.material = material
        self._elastic = material.pack()
        self._flow = material.flow.pack()
        #: True with classic Taylor-Quinney heating: ``UpdateResult.heat_source`` is not part of
        #: the potential and the caller must add it (see :class:`UpdateResult`).
        self.explicit_heating = material.explicit_heating
        self._beta_tq = material.taylor_quinney_coefficient
        self._start_k: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (F_n, T_n, k J C^-1)

    def init_state(self, store: FieldStore, temperature_K: np.ndarray | float) -> None:
        """Attach the state fields: undeformed, no plastic strain, at the given temperature."""
        m = store.count
        T = np.broadcast_to(np.asarray(temperature_K, dtype=float), (m,)).copy()
        eye = np.broadcast_to(np.eye(3), (m, 3, 3)).copy()
        store.add("Fp", eye.copy())
        store.add("p", np.zeros(m))
        store.add("rho_eta", np.zeros(m))
        store.add("free_energy", np.zeros(m))
        store.add("F_prev", eye.copy())
        store.add("T_prev", T.copy())
        store.add("dissipation", np.zeros(m))
        store.add("heat_rate", np.zeros(m))
        res = self.evaluate(store, eye, T, dt=1.0)
        self._check(res, "initial state")
        store["rho_eta"][:] = res.rho_eta
        store["free_energy"][:] = res.free_energy

    def _start_conductivity(self, store: FieldStore) -> np.ndarray:
        """``k(T_n) J C^-1`` (m, 3, 3) of the step start, computed once a step: kept with copies of
        the F_prev and T_prev it came from and compared with them entry by entry (the store is
        committed in place, so its arrays' identity says nothing)."""
        F_n, T_n = store["F_prev"], store["T_prev"]
        kept = self._start_k
        if kept is None or not (np.array_equal(kept[0], F_n) and np.array_equal(kept[1], T_n)):
            kept = (F_n.copy(), T_n.copy(), start_conductivity(F_n, T_n, self.material.conductivity_W_mK))
            self._start_k = kept
        return kept[2]

    def evaluate(self, store: FieldStore, F: np.ndarray, T: np.ndarray, dt: float,
                 grad_T: np.ndarray | None = None) -> UpdateResult:
        """W_n and derivatives at trial F (m, 3, 3) and T (m,) K for a step of dt seconds.

        grad_T : (m, 3) reference temperature gradient, K/m; when given, the conduction term
            (formulation notes section 2) is evaluated too, with J C^-1 and T at the start
            of the step.
        """
        m = store.count
        F = np.ascontiguousarray(F, dtype=float).reshape(m, 3, 3)
        T = np.ascontiguousarray(np.broadcast_to(np.asarray(T, dtype=float), (m,)))
        P = np.empty((m, 3, 3))
        A = np.empty((m, 3, 3, 3, 3))
        dPdT = np.empty((m, 3, 3))
        Fp = np.empty((m, 3, 3))
        sc = np.empty((m, 10))
        kernel = update_many if m >= PARALLEL_THRESHOLD else update_serial
        scale = store["flow_scale"] if "flow_scale" in store.names() else np.ones(m)
        kernel(F, T, store["Fp"], store["p"], store["T_prev"], store["rho_eta"], store["free_energy"], float(dt),
               self._elastic, *self._flow, np.ascontiguousarray(scale, dtype=float), P, A, dPdT, Fp, sc)
        conduction = None
        if grad_T is not None:
            conduction = conduction_terms_at(np.asarray(grad_T, dtype=float).reshape(m, 3),
                                             self._start_conductivity(store), store["T_prev"], dt)
        work = sc[:, 7] * sc[:, 8]
        heat = self._beta_tq * work if self.explicit_heating else sc[:, 6]
        return UpdateResult(value=sc[:, 0], P=P, A=A, dPdT=dPdT, dWdT=sc[:, 1], d2WdT2=sc[:, 2], Fp=Fp,
                            p=sc[:, 3], rho_eta=sc[:, 4], free_energy=sc[:, 5], step_dissipation=sc[:, 6],
                            mises_kirchhoff=sc[:, 7], dp=sc[:, 8], status=sc[:, 9].astype(np.int64),
                            plastic_work=work, heat_source=heat, conduction=conduction, dt=float(dt))

    @staticmethod
    def _check(res: UpdateResult, when: str) -> None:
        bad = np.flatnonzero(res.status != 0)
        if bad.size:
            i = int(bad[0])
            why = {BAD_JACOBIAN: "det F <= 0 or T <= 0", NOT_CONVERGED: "return map did not converge",
                   MODULI_VANISH: "elastic moduli vanish: c_E (T - T_r) > 0.95"}.get(
                int(res.status[i]), "unknown failure")
            raise ConstitutiveError(f"{when}: constitutive update failed at {bad.size} point(s), "
                                    f"first at point {i}: {why}")

    def commit(self, store: FieldStore, F: np.ndarray, T: np.ndarray, res: UpdateResult) -> None:
        """Make the converged trial state of ``res`` the state at the start of the next step."""
        self._check(res, "commit")
        store["Fp"][:] = res.Fp
        store["p"][:] = res.p
        store["rho_eta"][:] = res.rho_eta
        store["free_energy"][:] = res.free_energy
        store["F_prev"][:] = F
        store["T_prev"][:] = T
        store["dissipation"][:] += res.heat_source
        store["heat_rate"][:] = res.heat_source / res.dt if res.dt > 0.0 else 0.0
