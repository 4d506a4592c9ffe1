"""Material library: finite-strain thermo-visco-plasticity in the variational framework.

``Material`` (constants + flow-stress law), ``ConstitutiveUpdate`` (vectorised update
with consistent tangents), ``preset`` (shipped materials) and the homogeneous driver.
"""

from lmesim.materials.driver import History, Loading, run_material_point
from lmesim.materials.material import FlowDomain, FlowStress, Material, MaterialError, blended, single_law
from lmesim.materials.presets import PRESETS, preset
from lmesim.materials.state import ConstitutiveError, ConstitutiveUpdate, UpdateResult

__all__ = ["FlowDomain", "FlowStress", "Material", "MaterialError", "blended", "single_law", "PRESETS", "preset",
           "ConstitutiveError", "ConstitutiveUpdate", "UpdateResult", "History", "Loading", "run_material_point"]
