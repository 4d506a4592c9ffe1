"""What every stepping analysis shares in ``[time]``: the step-count guard and its checks."""

from __future__ import annotations

from typing import Any

from lmesim.core.case import Case
from lmesim.core.schema import Key, at_least
from lmesim.solvers.stepping import count_steps

#: Default of ``[time] max_steps``.
DEFAULT_MAX_STEPS = 1_000_000

MAX_STEPS = Key(int, DEFAULT_MAX_STEPS, "largest number of time steps accepted", at_least(1))


def check_time(case: Case, time_section: dict[str, Any]) -> int:
    """Checks shared by stepping analyses: dt_s <= end_s, the step count below max_steps. Returns the count."""
    t = time_section
    if t["dt_s"] > t["end_s"]:
        raise case.error(f"[time] dt_s = {t['dt_s']:g} exceeds end_s = {t['end_s']:g}")
    if t.get("dt_initial_s") is not None and t["dt_initial_s"] > t["dt_s"]:
        raise case.error(f"[time] dt_initial_s = {t['dt_initial_s']:g} exceeds dt_s = {t['dt_s']:g}")
    n = count_steps(t["end_s"], t["dt_s"], t.get("dt_initial_s"), t.get("growth", 1.0))
    if n > t["max_steps"]:
        raise case.error(f"[time] end_s = {t['end_s']:g} s with dt_s = {t['dt_s']:g} s makes {n:.3g} steps, more "
                         f"than max_steps = {t['max_steps']} (raise [time] max_steps to run it)")
    return n
