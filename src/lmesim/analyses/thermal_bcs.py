"""The thermal ``[[bc]]`` types of the coupled analysis: those of the linear thermal analyses, a
convection coefficient that may be a table of the surface temperature, and radiation to ambient.

The linear analyses (``thermal_steady``, ``thermal_transient``) keep the plain forms
(:data:`lmesim.analyses.thermal.THERMAL_BCS`): radiation and a temperature-dependent ``h``
make the heat equation nonlinear, which their linear solver does not do. SI units: W/(m^2 K),
K; the emissivity is a number in [0, 1].
"""

from __future__ import annotations

from typing import Any

from lmesim.analyses.common import REGION
from lmesim.analyses.thermal import THERMAL_BCS
from lmesim.core.case import time_value
from lmesim.core.schema import REQUIRED, Key, in_range, positive
from lmesim.materials.tables import TemperatureTable, number_or_table
from lmesim.physics.conditions import Convection, Radiation

_VALUE = (float, dict)

COUPLED_THERMAL_BCS = {
    "temperature": THERMAL_BCS["temperature"],
    "heat_flux": THERMAL_BCS["heat_flux"],
    "convection": {**THERMAL_BCS["convection"],
                   "h_W_m2K": Key(_VALUE, REQUIRED, "convection coefficient, W/(m^2 K): a number or {temperatures_K, "
                                  "values} against the surface temperature (piecewise linear, constant beyond its "
                                  "ends)", number_or_table("non_negative"))},
    "radiation": {"region": REGION,
                  "emissivity": Key(float, REQUIRED, "emissivity eps of the grey surface, in [0, 1]: loss eps sigma "
                                    "(T^4 - T_a^4), sigma = 5.670374419e-8 W/(m^2 K^4)", in_range(0.0, 1.0, True)),
                  "ambient_temperature_K": Key(_VALUE, REQUIRED, "temperature T_a of the surroundings, K (number or "
                                               "{times_s, values})", positive)},
}


def surface_loss(bc: dict[str, Any], points, src: str) -> Convection | Radiation:
    """The :class:`Convection` or :class:`Radiation` of a ``convection`` / ``radiation`` [[bc]] on ``points``."""
    where = bc["where"]
    if bc["type"] == "radiation":
        return Radiation(points, float(bc["emissivity"]),
                         time_value(bc["ambient_temperature_K"], f"{where} ambient_temperature_K", src))
    h = bc["h_W_m2K"]
    coefficient = TemperatureTable.from_value(h) if isinstance(h, dict) else float(h)
    return Convection(points, coefficient, time_value(bc["air_temperature_K"], f"{where} air_temperature_K", src))


def by_kind(losses: list[Convection | Radiation]) -> tuple[list[Convection], list[Radiation]]:
    """(convections, radiations) of a list of surface losses, in their order."""
    return [c for c in losses if isinstance(c, Convection)], [c for c in losses if isinstance(c, Radiation)]
