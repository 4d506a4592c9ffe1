"""Case files: TOML description of a run, validated before anything runs.

See ``docs/cases.md`` for every key. All quantities are SI and the unit is part
of the key name. :func:`load_case` returns a :class:`Case` or raises
:class:`CaseError` with one line naming the file and key.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lmesim.core.schema import (
    REQUIRED,
    CaseError,
    Key,
    in_range,
    non_negative,
    one_of,
    positive,
    validate_table,
)
from lmesim.physics.conditions import TimeFunction

ANALYSES = ("thermal_steady", "thermal_transient", "elastic_static", "material_point")
SHAPES = ("segment", "rectangle", "box", "rz_section", "mesh")
BC_TYPES = ("temperature", "heat_flux", "convection", "displacement", "affine_displacement", "traction")

CASE = {
    "name": Key(str, REQUIRED, "case name, used in outputs"),
    "analysis": Key(str, REQUIRED, "thermal_steady | thermal_transient | elastic_static | material_point",
                    one_of(*ANALYSES)),
    "description": Key(str, "", "free text"),
}

GEOMETRY = {
    "shape": Key(str, REQUIRED, "segment | rectangle | box | rz_section | mesh", one_of(*SHAPES)),
    "kind": Key(str, "planar", "planar | axisymmetric (rz_section is always axisymmetric)",
                one_of("planar", "axisymmetric")),
    "origin_m": Key(list, None, "lower corner, m"),
    "size_m": Key(list, None, "edge lengths, m", positive),
    "divisions": Key(list, None, "intervals per direction (integers >= 1)", positive),
    "r_inner_m": Key(float, 0.0, "inner radius of an rz_section, m (0: solid bar)", non_negative),
    "r_outer_m": Key(float, None, "outer radius of an rz_section, m", positive),
    "z0_m": Key(float, 0.0, "lower end of an rz_section, m"),
    "length_m": Key(float, None, "axial length of an rz_section, m", positive),
    "perturbation": Key(float, 0.0, "random node offset as a fraction of the spacing, [0, 0.5)",
                        in_range(0.0, 0.5 - 1e-12, closed=True)),
    "seed": Key(int, 0, "random seed of the perturbation"),
    "file": Key(str, None, "mesh file (Gmsh .msh or any meshio format), relative to the case file"),
    "points_per_simplex": Key(int, 3, "material points per simplex: 1, 3, 4, 6 (2D); 1, 4 (3D)"),
}

BASIS = {
    "gamma": Key(float, 1.8, "LME locality parameter gamma = beta h^2 (dimensionless, > 0)", positive),
    "support_tol": Key(float, 1e-10, "support truncation TOL: neighbours within h sqrt(-ln TOL/gamma)",
                       in_range(0.0, 1.0)),
    "newton_tol": Key(float, 1e-14, "tolerance on the dimensionless LME residual |r|", positive),
    "gradient_correction": Key((bool, str), True, "true (test-side, Petrov-Galerkin) | false | \"symmetric\" "
                               "(one corrected gradient on both sides: symmetric stiffness)",
                               lambda v: None if isinstance(v, bool) or v == "symmetric"
                               else 'must be true, false or "symmetric"'),
}

MATERIAL = {
    "preset": Key(str, None, "shipped material (docs/materials.md); the keys below override it"),
    "name": Key(str, None, "material label (default: the preset's name, or 'user')"),
    "density_kg_m3": Key(float, None, "density, kg/m^3", positive),
    "conductivity_W_mK": Key(float, None, "thermal conductivity, W/(m K)", positive),
    "heat_capacity_J_kgK": Key(float, None, "specific heat capacity, J/(kg K)", positive),
    "young_Pa": Key(float, None, "Young's modulus, Pa", positive),
    "poisson": Key(float, None, "Poisson's ratio, in (-1, 0.5)", in_range(-1.0, 0.5)),
    "expansion_1_K": Key(float, None, "linear thermal expansion coefficient alpha, 1/K"),
    "reference_temperature_K": Key(float, None, "stress-free reference temperature T_r, K", positive),
    "modulus_temperature_coefficient_1_K": Key(float, None, "c_E in E(T) = E (1 - c_E (T - T_r)), 1/K",
                                               non_negative),
    "dissipated_fraction": Key(float, None, "dissipated share of the rate-independent plastic work, [0, 1] "
                               "(applies to every flow-stress domain)", in_range(0.0, 1.0, closed=True)),
    "flow_stress": Key(list, None, "flow-stress law: [[material.flow_stress]] tables, one per temperature domain"),
}

FLOW_DOMAIN = {
    "model": Key(str, REQUIRED, "power_law | norton_hoff | johnson_cook | zerilli_armstrong | linear"),
    "dissipated_fraction": Key(float, 1.0, "dissipated share of the rate-independent plastic work, [0, 1]",
                               in_range(0.0, 1.0, closed=True)),
    "below_K": Key(float, None, "upper end of this temperature domain (all domains but the last), K", positive),
    "blend_width_K": Key(float, None, "width of the smooth blend into the next domain, K", positive),
}

LOADING = {
    "path": Key(str, REQUIRED, "uniaxial_strain_rate | uniaxial_stress | simple_shear",
                one_of("uniaxial_strain_rate", "uniaxial_stress", "simple_shear")),
    "strain_rate_1_s": Key((float, dict), None, "true axial strain rate or shear rate, 1/s (number or table)"),
    "stress_Pa": Key((float, dict), None, "axial Cauchy stress for uniaxial_stress, Pa (number or table)"),
    "temperature": Key(str, "imposed", "imposed | adiabatic", one_of("imposed", "adiabatic")),
    "temperature_K": Key((float, dict), 293.15, "imposed temperature history, or the initial one when "
                         "adiabatic, K (number or table)", positive),
}

VARIANT = {
    "name": Key(str, REQUIRED, "variant name, used in history.csv column names"),
    "dissipated_fraction": Key(float, None, "override of the dissipated fraction, [0, 1]",
                               in_range(0.0, 1.0, closed=True)),
    "strain_rate_1_s": Key((float, dict), None, "override of [loading] strain_rate_1_s"),
    "stress_Pa": Key((float, dict), None, "override of [loading] stress_Pa"),
    "temperature": Key(str, None, "override of [loading] temperature", one_of("imposed", "adiabatic")),
    "temperature_K": Key((float, dict), None, "override of [loading] temperature_K", positive),
}

INITIAL = {
    "temperature_K": Key(float, 293.15, "initial temperature, K", positive),
}

TIME = {
    "end_s": Key(float, REQUIRED, "end time, s", positive),
    "dt_s": Key(float, REQUIRED, "(largest) time step, s", positive),
    "dt_initial_s": Key(float, None, "first time step, s (grows by 'growth' up to dt_s)", positive),
    "capacity_matrix": Key(str, "consistent", "consistent | lumped (row-sum) capacity matrix, transient thermal",
                           one_of("consistent", "lumped")),
    "growth": Key(float, 1.0, "time-step growth factor per step, >= 1",
                  lambda v: None if v >= 1.0 else "must be >= 1"),
}

OUTPUT = {
    "field_every": Key(int, 0, "time steps between field frames (0: about 20 frames); the last is always written",
                       non_negative),
    "plots": Key(bool, True, "write PNG plots"),
}

PROBE = {
    "name": Key(str, REQUIRED, "probe name, used in history.csv column names"),
    "point": Key(list, REQUIRED, "reference coordinates, m"),
}

REFERENCE = {
    "solution": Key(str, REQUIRED, "slab_step (conduction, section 4.4) | affine (patch test, section 4.1)",
                    one_of("slab_step", "affine")),
    "length_m": Key(float, None, "slab_step: slab length, m", positive),
    "initial_K": Key(float, None, "slab_step: initial temperature, K", positive),
    "imposed_K": Key(float, None, "slab_step: temperature imposed on x = 0, K", positive),
    "map": Key(list, None, "affine: the map A of x -> A x (d x d)"),
}

_VALUE = (float, dict)
BC = {
    "temperature": {"region": Key((str, dict), REQUIRED, "region"),
                    "value_K": Key(_VALUE, REQUIRED, "temperature, K (number or {times_s, values})",
                                   positive)},
    "heat_flux": {"region": Key((str, dict), REQUIRED, "region"),
                  "value_W_m2": Key(_VALUE, REQUIRED, "heat flux into the body, W/m^2")},
    "convection": {"region": Key((str, dict), REQUIRED, "region"),
                   "h_W_m2K": Key(float, REQUIRED, "convection coefficient, W/(m^2 K)", non_negative),
                   "air_temperature_K": Key(_VALUE, REQUIRED, "ambient temperature, K", positive)},
    "displacement": {"region": Key((str, dict), REQUIRED, "region"),
                     **{f"{c}_m": Key(_VALUE, None, f"displacement component {c}, m") for c in "xyzr"}},
    "affine_displacement": {"region": Key((str, dict), REQUIRED, "region"),
                            "map": Key(list, REQUIRED, "matrix A (d x d): nodes move to A x, u = (A - I) x")},
    "traction": {"region": Key((str, dict), REQUIRED, "region"),
                 **{f"{c}_Pa": Key(_VALUE, None, f"traction component {c}, Pa") for c in "xyzr"}},
}

SECTIONS = {"case": CASE, "geometry": GEOMETRY, "basis": BASIS, "material": MATERIAL,
            "initial": INITIAL, "time": TIME, "output": OUTPUT, "reference": REFERENCE, "loading": LOADING}
ARRAYS = {"bc", "probe", "variant"}


@dataclass
class Case:
    """A validated case: one dict per section, plus the bc and probe lists."""

    path: Path
    sections: dict[str, dict[str, Any]]
    bcs: list[dict[str, Any]] = field(default_factory=list)
    probes: list[dict[str, Any]] = field(default_factory=list)
    variants: list[dict[str, Any]] = field(default_factory=list)

    def __getitem__(self, name: str) -> dict[str, Any]:
        return self.sections[name]

    @property
    def analysis(self) -> str:
        return self.sections["case"]["analysis"]

    @property
    def name(self) -> str:
        return self.sections["case"]["name"]


def load_case(path: str | Path, overrides: dict[str, dict[str, Any]] | None = None) -> Case:
    """Read and validate a case file.

    Parameters
    ----------
    path : the TOML file
    overrides : {section: {key: value}} applied before validation (reduced CI runs)
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise CaseError(f"{src}: case file not found")
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{src}: not valid TOML: {exc}") from None
    for section, values in (overrides or {}).items():
        raw.setdefault(section, {}).update(values)
    for section in raw:
        if section not in SECTIONS and section not in ARRAYS:
            raise CaseError(f"{src}: unknown section [{section}] "
                            f"(allowed: {', '.join(sorted(SECTIONS) + ['[[bc]]', '[[probe]]', '[[variant]]'])})")
    sections = {}
    point_case = isinstance(raw.get("case"), dict) and raw["case"].get("analysis") == "material_point"
    needed = ("case", "loading", "time") if point_case else ("case", "geometry")
    for name, spec in SECTIONS.items():
        if point_case and name in ("geometry", "basis") and name in raw:
            raise CaseError(f"{src}: [{name}] does not apply to a material_point analysis (one homogeneous point)")
        if not point_case and name == "loading" and name in raw:
            raise CaseError(f"{src}: [loading] applies to a material_point analysis only (use [[bc]])")
        if name in raw or name in needed:
            sections[name] = validate_table(raw.get(name, {}), spec, f"[{name}]", src)
        elif name in ("reference", "time", "loading", "geometry"):
            sections[name] = {}
        else:
            sections[name] = validate_table({}, spec, f"[{name}]", src)
    case = Case(path, sections)
    if not point_case:
        _check_geometry(case, src)
    _check_material(case, src)
    for i, variant in enumerate(_array(raw, "variant", src)):
        if not point_case:
            raise CaseError(f"{src}: [[variant]] applies to a material_point analysis only")
        checked = validate_table(variant, VARIANT, f"[[variant]] #{i + 1}", src)
        if any(v["name"] == checked["name"] for v in case.variants):
            raise CaseError(f"{src}: [[variant]] #{i + 1} name {checked['name']!r} is used twice")
        case.variants.append(checked)
    for i, bc in enumerate(_array(raw, "bc", src)):
        where = f"[[bc]] #{i + 1}"
        kind = bc.get("type")
        if kind not in BC:
            raise CaseError(f"{src}: {where} type = {kind!r} must be one of {', '.join(BC_TYPES)}")
        body = {k: v for k, v in bc.items() if k != "type"}
        checked = validate_table(body, BC[kind], f"{where} ({kind})", src)
        checked["type"] = kind
        checked["where"] = where
        case.bcs.append(checked)
    names = set()
    for i, probe in enumerate(_array(raw, "probe", src)):
        checked = validate_table(probe, PROBE, f"[[probe]] #{i + 1}", src)
        if checked["name"] in names:
            raise CaseError(f"{src}: [[probe]] #{i + 1} name {checked['name']!r} is used twice")
        names.add(checked["name"])
        case.probes.append(checked)
    _check_analysis(case, src)
    return case


def _array(raw: dict, key: str, src: str) -> list[dict]:
    value = raw.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise CaseError(f"{src}: {key} must be an array of tables, written [[{key}]]")
    return value


def _check_geometry(case: Case, src: str) -> None:
    g = case["geometry"]
    shape = g["shape"]
    needed = {"segment": ("origin_m", "size_m", "divisions"), "rectangle": ("origin_m", "size_m", "divisions"),
              "box": ("origin_m", "size_m", "divisions"), "rz_section": ("r_outer_m", "length_m", "divisions"),
              "mesh": ("file",)}[shape]
    for key in needed:
        if g[key] is None:
            raise CaseError(f"{src}: [geometry] shape = {shape!r} needs {key!r} ({GEOMETRY[key].doc})")
    dim = {"segment": 1, "rectangle": 2, "box": 3, "rz_section": 2}.get(shape)
    for key in ("origin_m", "size_m", "divisions"):
        if dim is not None and g[key] is not None and key in needed:
            if len(g[key]) != dim or not all(isinstance(v, int | float) for v in g[key]):
                raise CaseError(f"{src}: [geometry] {key} = {g[key]!r} must be {dim} number(s) for a {shape}")
    if g["divisions"] is not None and not all(isinstance(v, int) and v >= 1 for v in g["divisions"]):
        raise CaseError(f"{src}: [geometry] divisions = {g['divisions']!r} must be integers >= 1")
    if shape == "rz_section":
        g["kind"] = "axisymmetric"
        if g["divisions"] is not None and len(g["divisions"]) != 2:
            raise CaseError(f"{src}: [geometry] divisions must be [n_r, n_z] for an rz_section")
        if g["r_outer_m"] <= g["r_inner_m"]:
            raise CaseError(f"{src}: [geometry] r_outer_m = {g['r_outer_m']} must exceed r_inner_m = {g['r_inner_m']}")
    if shape == "mesh":
        path = (case.path.parent / g["file"]).resolve()
        if not path.is_file():
            raise CaseError(f"{src}: [geometry] file = {g['file']!r}: mesh file {path} not found")
        g["file"] = str(path)


def _check_material(case: Case, src: str) -> None:
    mat = case["material"]
    if mat["preset"] is not None:
        from lmesim.materials.presets import PRESETS, preset

        if mat["preset"] not in PRESETS:
            raise CaseError(f"{src}: [material] preset = {mat['preset']!r} is not a shipped material "
                            f"(have {', '.join(PRESETS)})")
        base = preset(mat["preset"])
        for key in ("density_kg_m3", "conductivity_W_mK", "heat_capacity_J_kgK", "young_Pa", "poisson"):
            if mat[key] is None:
                mat[key] = getattr(base, key)
    if case.analysis == "material_point":
        from lmesim.analyses.material_point import build_material

        build_material(case, src)  # raises CaseError naming the key
        return
    if mat["flow_stress"] is not None:
        raise CaseError(f"{src}: [[material.flow_stress]] applies to a material_point analysis only (for now)")
    needs = {"thermal_steady": ("conductivity_W_mK",),
             "thermal_transient": ("density_kg_m3", "conductivity_W_mK", "heat_capacity_J_kgK"),
             "elastic_static": ("young_Pa", "poisson")}[case.analysis]
    for key in needs:
        if case["material"].get(key) is None:
            raise CaseError(f"{src}: [material] {key} is required for analysis "
                            f"{case.analysis!r} ({MATERIAL[key].doc})")


def _check_analysis(case: Case, src: str) -> None:
    if case.analysis == "material_point":
        if case.bcs or case.probes:
            raise CaseError(f"{src}: [[bc]] and [[probe]] do not apply to a material_point analysis "
                            "(use [loading] and [[variant]])")
        if case["reference"]:
            raise CaseError(f"{src}: [reference] does not apply to a material_point analysis")
        from lmesim.analyses.material_point import check_loading

        check_loading(case, src)
        return
    thermal = case.analysis.startswith("thermal")
    allowed = {"temperature", "heat_flux", "convection"} if thermal else {
        "displacement", "affine_displacement", "traction"}
    for bc in case.bcs:
        if bc["type"] not in allowed:
            raise CaseError(f"{src}: {bc['where']} type = {bc['type']!r} does not apply to a "
                            f"{case.analysis} analysis (use {', '.join(sorted(allowed))})")
    if case.analysis == "thermal_transient" and not case.sections.get("time"):
        raise CaseError(f"{src}: [time] with end_s and dt_s is required for a transient analysis")
    ref = case["reference"]
    if ref:
        needs = {"slab_step": ("length_m", "initial_K", "imposed_K"), "affine": ("map",)}[ref["solution"]]
        for key in needs:
            if ref[key] is None:
                raise CaseError(f"{src}: [reference] solution = {ref['solution']!r} needs {key!r}")
        if (ref["solution"] == "slab_step") != thermal:
            raise CaseError(f"{src}: [reference] solution = {ref['solution']!r} does not apply to "
                            f"a {case.analysis} analysis")


def time_value(v: Any, where: str, src: str) -> Any:
    """A number, or a TimeFunction from a ``{times_s, values}`` table (CaseError if malformed)."""
    if isinstance(v, dict):
        if set(v) != {"times_s", "values"}:
            raise CaseError(f"{src}: {where}: a time table needs exactly the keys times_s and values")
        try:
            return TimeFunction.from_lists(v["times_s"], v["values"])
        except (TypeError, ValueError) as exc:
            raise CaseError(f"{src}: {where}: {exc}") from None
    return float(v)
