"""lmesim: meshfree Local Maximum Entropy thermo-mechanics.

SI units everywhere: metres, seconds, kelvin, pascals, watts, kilograms.
"""

__version__ = "0.1.0"

from lmesim.app.runner import check_case, run_case  # noqa: E402

__all__ = ["__version__", "check_case", "run_case"]
