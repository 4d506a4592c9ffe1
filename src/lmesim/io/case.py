"""Case files: the TOML description of a run, validated before anything runs.

See ``docs/cases.md`` for every key. All quantities are SI and the unit is part of
the key name. :func:`load_case` reads the file, finds the analysis in ``[case]``,
validates every section against what that analysis declares
(:class:`lmesim.analyses.base.Analysis`), refuses sections and keys it would ignore,
and returns a :class:`~lmesim.core.case.Case` or raises
:class:`~lmesim.core.errors.CaseError` with one line naming the file and key.
"""

from __future__ import annotations

import copy
import difflib
import json
import re
import tomllib
from pathlib import Path
from typing import Any

from lmesim.analyses.base import Analysis, analyses
from lmesim.analyses.material_keys import MATERIAL
from lmesim.core.case import Case
from lmesim.core.errors import CaseError
from lmesim.core.schema import REQUIRED, Key, label, non_negative, positive, validate_table
from lmesim.io.keypaths import Override, OverrideError, apply_overrides, normalise_overrides

__all__ = ["CASE", "OUTPUT", "Case", "CaseError", "OverrideError", "build_analysis", "load_case", "read_toml",
           "resolved_toml"]

CASE = {
    "name": Key(str, REQUIRED, "case name, used in outputs (printable, no commas or colons)", label),
    "analysis": Key(str, REQUIRED, "the analysis to run (docs/cases.md lists them)"),
    "description": Key(str, "", "free text"),
}

#: the largest number of ``[output] snapshot_times_s``
MAX_SNAPSHOTS = 12


def _snapshot_times_problem(v: Any) -> str | None:
    """What is wrong with an ``[output] snapshot_times_s`` list (None: fine; NaN is refused by the schema)."""
    if not isinstance(v, list):
        return None  # the type check says it
    if not v:
        return "must hold at least one time"
    if len(v) > MAX_SNAPSHOTS:
        return f"must hold at most {MAX_SNAPSHOTS} times"
    if any(isinstance(x, bool) or not isinstance(x, int | float) for x in v):
        return "must be a list of times in s (numbers)"
    if any(x < 0 for x in v):
        return "must be times >= 0 s"
    if any(b <= a for a, b in zip(v, v[1:], strict=False)):
        return "must increase strictly (one panel per time, in order)"
    return None


OUTPUT = {
    "field_every": Key(int, 0, "time steps between field frames (0: about 20 frames, per [[phase]] in a "
                 "thermomechanical run, with each phase's end); the initial state (step 0) and the last step are "
                 "always written",
                       non_negative),
    "plots": Key(bool, True, "write PNG plots"),
    "haz_temperature_K": Key(float, 1000.0, "peak temperature that bounds the heat-affected zone of a coupled "
                             "thermomechanical run (haz_width_mm metrics, the HAZ outline of peak_temperature.png), "
                             "K; default 1000 K (727 degC: the Ac1 of carbon steels such as P265GH, the Fe-C "
                             "eutectoid line)", positive),
    "snapshot_times_s": Key(list, None, "times of the panels of weld_snapshots.png (the deformed wall coloured by "
                            "temperature) of a thermomechanical run with a turning contact_plane, s: a list of at "
                            "most 12 times >= 0 (the state at the end of the first step that reaches each); "
                            "default: the end of each [[phase]] but the last; the last step is always shown",
                            _snapshot_times_problem),
}

#: Largest case file read (a guard against pointing lmesim at a binary or a huge file).
MAX_CASE_BYTES = 10 * 1024 * 1024


def read_toml(path: Path) -> dict[str, Any]:
    """The parsed TOML of ``path``; CaseError for a missing, binary, non-UTF-8 or malformed file."""
    src = str(path)
    if not path.is_file():
        raise CaseError(f"{src}: case file not found" if not path.exists() else f"{src}: not a file")
    if path.stat().st_size > MAX_CASE_BYTES:
        raise CaseError(f"{src}: {path.stat().st_size} bytes is too large for a case file")
    data = path.read_bytes()
    if b"\x00" in data:
        raise CaseError(f"{src}: not a text file (it contains NUL bytes)")
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark, as some Windows editors write, is fine
    except UnicodeDecodeError as exc:
        raise CaseError(f"{src}: not UTF-8 text (byte {exc.start}); case files are UTF-8 TOML") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{src}: not valid TOML: {exc}") from None
    except RecursionError:
        raise CaseError(f"{src}: not a case file: arrays or tables are nested too deeply") from None


def _elsewhere(section: str, here: type[Analysis]) -> dict[str, str]:
    """{key: reason} for the keys of ``section`` that other analyses read but ``here`` does not."""
    out: dict[str, str] = {}
    for name, cls in analyses().items():
        if cls is here:
            continue
        for key in cls.sections.get(section, {}):
            if key not in here.sections.get(section, {}):
                out.setdefault(key, f"the {here.name} analysis does not read it (it belongs to {name})")
    return out


def load_case(path: str | Path, overrides: Any = None) -> Case:
    """Read and validate a case file, with overrides applied before validation.

    Parameters
    ----------
    path : the TOML file
    overrides : key paths and their values (:func:`lmesim.io.keypaths.normalise_overrides`:
        ``{"material.young_Pa": 2.1e11}``, ``{"time": {"end_s": 1.0}}`` or
        ``["bc[ram].force_N.values=[0, -1e4]"]``), docs/cases.md "Overrides"

    Raises
    ------
    CaseError
        one line naming the file and the key; an :class:`OverrideError` naming the
        override when the file alone is valid and an override makes it invalid.
    """
    if not isinstance(path, str | Path):
        raise CaseError(f"{path!r}: a case file is named by a path")
    path = Path(path)
    raw = read_toml(path)
    changes = normalise_overrides(overrides)
    if not changes:
        return _validate(raw, path, [])
    resolved = apply_overrides(copy.deepcopy(raw), changes)
    try:
        return _validate(resolved, path, changes)
    except OverrideError:
        raise
    except CaseError as exc:
        raise _blame(exc, raw, path, changes) from None


def _blame(exc: CaseError, raw: dict[str, Any], path: Path, changes: list[Override]) -> CaseError:
    """The error of a case made invalid by its overrides, naming the ones that do it.

    The file alone, then each override alone on it, is validated again: an override that
    fails alone is named; when only their combination fails, all are named. An error of
    the file itself is returned as it is.
    """
    try:
        _validate(copy.deepcopy(raw), path, [])
    except CaseError as base:
        if str(base) == str(exc):
            return exc
    culprits = []
    for ov in changes:
        try:
            _validate(apply_overrides(copy.deepcopy(raw), [ov]), path, [ov])
        except CaseError:
            culprits.append(ov)
    message = str(exc).removeprefix(f"{path}: ")
    named = culprits or changes
    return OverrideError(f"{'; '.join(ov.label for ov in named)}: {message}")


def resolved_toml(case: Case) -> str:
    """The case file as it ran: its tables after the overrides, as TOML text (comments are not kept).

    ``[geometry] file`` is written as an absolute path, so that the file runs from any folder
    (``lmesim run RUN_DIR/case.toml``).
    """
    raw = copy.deepcopy(case.raw)
    geometry = raw.get("geometry")
    if isinstance(geometry, dict) and isinstance(geometry.get("file"), str):
        geometry["file"] = str((case.path.parent / geometry["file"]).resolve())
    lines = [f"# {case.name}: the case as run by lmesim, from {case.path.resolve()}"]
    lines += [f"# override {p} = {toml_value(v)}" for p, v in case.overrides]

    def tables(v: Any) -> list[dict]:  # the entries of a section ([key]) or an array of tables ([[key]])
        if isinstance(v, dict):
            return [v]
        return v if isinstance(v, list) and v and all(isinstance(e, dict) for e in v) else []

    lines += [f"{k} = {toml_value(v)}" for k, v in raw.items() if not tables(v)]
    for key, table in raw.items():
        for entry in tables(table):
            lines += ["", f"[{key}]" if isinstance(table, dict) else f"[[{key}]]"]
            lines += [f"{_toml_key(k)} = {toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"


def toml_value(v: Any) -> str:
    """One value as TOML text, on one line (tables inline); what :func:`tomllib.loads` reads back equal."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)  # 1e-05, inf, nan: TOML spells them so
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # JSON's escapes are TOML's basic-string escapes
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(e) for e in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {toml_value(e)}" for k, e in v.items()) + "}"
    raise TypeError(f"{v!r} is not a TOML value")


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_\-]+", key) else json.dumps(key, ensure_ascii=False)


def _validate(raw: dict[str, Any], path: Path, changes: list[Override]) -> Case:
    """The validated case of a parsed (and overridden) case file."""
    src = str(path)
    if "case" not in raw:
        raise CaseError(f"{src}: missing section [case] (with name and analysis)")
    case_table = validate_table(raw["case"], CASE, "[case]", src)
    known = analyses()
    cls = known.get(case_table["analysis"])
    if cls is None:
        close = difflib.get_close_matches(case_table["analysis"], list(known), n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise CaseError(f"{src}: [case] analysis = {case_table['analysis']!r} must be one of "
                        f"{', '.join(known)}{hint}")
    every_section = {s for c in known.values() for s in c.sections} | {"case", "output", "material"}
    every_array = {a for c in known.values() for a in c.arrays} | {"bc"}
    own_arrays = set(cls.arrays) | ({"bc"} if cls.bc_types else set())
    for section in raw:
        if section in ("case", "output", "material") or section in cls.sections or section in own_arrays:
            continue
        if section in every_section or section in every_array:
            shown = f"[[{section}]]" if section in every_array else f"[{section}]"
            raise CaseError(f"{src}: {shown} does not apply to the {cls.name} analysis "
                            f"(it reads: {', '.join(_allowed(cls))})")
        close = difflib.get_close_matches(section, [a.strip("[]") for a in _allowed(cls)], n=1, cutoff=0.6)
        hint = f"did you mean [{close[0]}]? " if close else ""
        raise CaseError(f"{src}: unknown section [{section}] ({hint}the {cls.name} analysis reads: "
                        f"{', '.join(_allowed(cls))})")
    sections: dict[str, dict[str, Any]] = {"case": case_table}
    given: dict[str, set[str]] = {}
    for name, spec in {"output": OUTPUT, **cls.sections}.items():
        table = raw.get(name)
        if table is None and name not in cls.required_sections:
            sections[name] = {} if name == "reference" else validate_table({}, spec, f"[{name}]", src)
            continue
        if table is None:
            raise CaseError(f"{src}: missing section [{name}], required by the {cls.name} analysis")
        sections[name] = validate_table(table, spec, f"[{name}]", src, _elsewhere(name, cls))
        given[name] = set(table) if isinstance(table, dict) else set()
    material = raw.get("material", {})
    material_spec = {k: MATERIAL[k] for k in cls.material_keys}
    not_here = {k: f"the {cls.name} analysis does not use it (it uses: "
                   f"{', '.join(k for k in cls.material_keys if k not in ('preset', 'name'))})"
                for k in MATERIAL if k not in material_spec}
    sections["material"] = {**{k: None for k in MATERIAL},
                            **validate_table(material, material_spec, "[material]", src, not_here)}
    given["material"] = set(material) if isinstance(material, dict) else set()
    case = Case(path, sections, given=given, raw=raw, overrides=[(ov.path, ov.value) for ov in changes],
                override_labels=[ov.label for ov in changes])
    for array in cls.arrays:
        spec = cls.arrays[array]
        seen: set[str] = set()
        for i, item in enumerate(_array(raw, array, src)):
            checked = validate_table(item, spec, f"[[{array}]] #{i + 1}", src)
            if checked["name"] in seen:
                raise CaseError(f"{src}: [[{array}]] #{i + 1} name {checked['name']!r} is used twice")
            seen.add(checked["name"])
            if array in ("probe", "variant"):
                (case.probes if array == "probe" else case.variants).append(checked)
            else:
                case.arrays.setdefault(array, []).append(checked)
    for i, bc in enumerate(_array(raw, "bc", src)):
        where = f"[[bc]] #{i + 1}"
        kind = bc.get("type")
        if "type" not in bc:
            raise CaseError(f"{src}: missing key 'type' in {where} (use {', '.join(cls.bc_types)})")
        if not isinstance(kind, str) or kind not in cls.bc_types:
            raise CaseError(f"{src}: {where} type = {kind!r} does not apply to the {cls.name} analysis "
                            f"(use {', '.join(cls.bc_types)})")
        body = {k: v for k, v in bc.items() if k != "type"}
        checked = validate_table(body, cls.bc_types[kind], f"{where} ({kind})", src)
        checked["type"] = kind
        checked["where"] = where
        case.bcs.append(checked)
    build_analysis(case).check()
    return case


def _allowed(cls: type[Analysis]) -> list[str]:
    return (["[case]", "[output]", "[material]"] + [f"[{s}]" for s in cls.sections]
            + [f"[[{a}]]" for a in (*cls.arrays, *(("bc",) if cls.bc_types else ()))])


def _array(raw: dict, key: str, src: str) -> list[dict]:
    value = raw.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise CaseError(f"{src}: {key} must be an array of tables, written [[{key}]]")
    return value


def build_analysis(case: Case) -> Analysis:
    """The analysis object of a validated case (not yet prepared)."""
    return analyses()[case.analysis](case)
