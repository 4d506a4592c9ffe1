"""Key paths into a case file, and the overrides (``--set PATH=VALUE``) that use them.

A key path names one value of a case file by its TOML keys, joined by dots:

* ``material.young_Pa``: a key of a section;
* ``initial.velocity_m_s[1]``: an entry of an array (from 0);
* ``bc[ram].force_N.values``: a key of the ``[[bc]]`` whose ``name`` is ``ram`` (``bc[4]``:
  the fifth ``[[bc]]``, for one without a name); the same for ``[[phase]]``, ``[[probe]]``
  and every other array of tables; ``bc["my weld"]`` quotes a name with odd characters;
* ``bc[ram].force_N.values[1]``: one entry of a loading table.

An override sets the value at a path before the case is validated; a table set on a table
is merged key by key (``time = {end_s = 1.0}`` changes ``end_s`` and keeps the rest). A
missing key of a section is added (the validation then says whether the analysis reads it);
a section that is not there is created; entries of arrays and arrays of tables are never
created (a typo in a name must not add a boundary condition). Errors are
:class:`OverrideError` (an input error, exit code 2) naming the override.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from lmesim.core.errors import CaseError

__all__ = ["Override", "OverrideError", "apply_overrides", "concrete_steps", "format_value", "get_value",
           "normalise_overrides", "parse_assignment", "parse_path", "plain"]

_NAME = r"[A-Za-z_][A-Za-z0-9_\-]*"
_SEGMENT = re.compile(rf"({_NAME})((?:\[(?:-?\d+|{_NAME}|\"[^\"\]]*\")\])*)")
_SELECTOR = re.compile(rf"\[(-?\d+|{_NAME}|\"[^\"\]]*\")\]")
#: a value that TOML refuses but reads as a word: taken as a string (``--set basis.volumetric=fbar``)
_BARE_WORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_.+\-]*$")


class OverrideError(CaseError):
    """An override that cannot be applied, or whose value the case's validation refuses."""


@dataclass(frozen=True)
class Override:
    """One override: the value set at a key path.

    Attributes
    ----------
    path : the key path as given (``bc[ram].force_N.values``)
    value : the value, TOML-typed (numbers, strings, booleans, lists, tables)
    label : how messages name it (``--set bc[ram].force_N.values=[...]`` or ``override 'path'``)
    """

    path: str
    value: Any
    label: str

    @property
    def steps(self) -> list[str | int]:
        return parse_path(self.path, self.label)


def parse_path(path: str, label: str | None = None) -> list[str | int]:
    """The steps of a key path: keys (str) and selectors (int index, or ``("name", text)`` as str ``=text``).

    Returns a list whose items are a key (``"bc"``), an index (``1``) or a name selector,
    written ``"=ram"`` so that it cannot be mistaken for a key. OverrideError on bad syntax.
    """
    where = label or f"key path {path!r}"
    if not isinstance(path, str) or not path.strip():
        raise OverrideError(f"{where}: the key path is empty (e.g. material.young_Pa)")
    steps: list[str | int] = []
    for part in _split_dots(path.strip(), where):
        m = _SEGMENT.fullmatch(part)
        if m is None:
            raise OverrideError(f"{where}: {part!r} is not a key (letters, digits, _ and -; entries as key[0] or "
                                f"bc[name])")
        steps.append(m.group(1))
        for sel in _SELECTOR.findall(m.group(2)):
            if re.fullmatch(r"-?\d+", sel):
                steps.append(int(sel))
            else:
                steps.append("=" + sel.strip('"'))
    return steps


def _split_dots(path: str, where: str) -> list[str]:
    """Split at the dots outside quotes and brackets."""
    parts, depth, quoted, start = [], 0, False, 0
    for i, ch in enumerate(path):
        if ch == '"':
            quoted = not quoted
        elif not quoted and ch == "[":
            depth += 1
        elif not quoted and ch == "]":
            depth -= 1
        elif ch == "." and depth == 0 and not quoted:
            parts.append(path[start:i])
            start = i + 1
    parts.append(path[start:])
    if quoted or depth != 0 or any(p == "" for p in parts):
        raise OverrideError(f"{where}: {path!r} is not a key path (e.g. material.young_Pa, bc[ram].force_N.values)")
    return parts


def _show(steps: list[str | int], upto: int) -> str:
    out = ""
    for s in steps[:upto]:
        if isinstance(s, int):
            out += f"[{s}]"
        elif s.startswith("="):
            out += f"[{s[1:]}]"
        else:
            out += ("." if out else "") + s
    return out


def parse_assignment(text: str) -> Override:
    """The override of a ``--set PATH=VALUE`` argument; VALUE is a TOML value (a bare word is a string)."""
    label = f"--set {text}"
    if not isinstance(text, str) or "=" not in text:
        raise OverrideError(f"{label}: write --set PATH=VALUE (e.g. --set material.young_Pa=2.1e11)")
    path, value_text = (s.strip() for s in text.split("=", 1))
    parse_path(path, label)
    if not value_text:
        raise OverrideError(f"{label}: no value after '=' (a number, a string, true/false, [a list] or "
                            "{a = table})")
    try:
        value = tomllib.loads(f"v = {value_text}")["v"]
    except tomllib.TOMLDecodeError:
        if not _BARE_WORD.fullmatch(value_text):
            raise OverrideError(f"{label}: {value_text!r} is not a TOML value (numbers as 2.1e11, strings in "
                                'quotes "...", lists as [1, 2], tables as {times_s = [...], values = [...]})') from None
        value = value_text
    return Override(path, value, label)


def plain(value: Any, where: str = "value") -> Any:
    """``value`` with tuples as lists and numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, Mapping):
        return {str(k): plain(v, where) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v, where) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, str | bytes):  # numpy arrays and scalars
        return plain(value.tolist(), where)
    if value is None:
        raise OverrideError(f"{where}: None is not a case-file value (TOML has no null)")
    if isinstance(value, bool | int | float | str):
        return value
    raise OverrideError(f"{where}: {value!r} ({type(value).__name__}) is not a case-file value (numbers, strings, "
                        "booleans, lists, tables)")


def normalise_overrides(overrides: Any) -> list[Override]:
    """The overrides of ``run_case(..., overrides=...)`` as a list.

    Accepted forms: ``{"material.young_Pa": 2.1e11, "bc[ram].force_N.values": [...]}``
    (key paths), ``{"time": {"end_s": 1.0}}`` (a section's keys, merged), a list of
    ``"PATH=VALUE"`` strings as ``--set`` takes them, and a list of :class:`Override`.
    """
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        out = []
        for path, value in overrides.items():
            if not isinstance(path, str):
                raise OverrideError(f"overrides: key {path!r} must be a key path string (e.g. 'material.young_Pa')")
            label = f"override {path!r}"
            out.append(Override(path, plain(value, label), label))
        return out
    if isinstance(overrides, str) or not isinstance(overrides, Sequence):
        raise OverrideError(f"overrides = {overrides!r}: give a dict {{key path: value}} or a list of "
                            "'PATH=VALUE' strings")
    out = []
    for item in overrides:
        if isinstance(item, Override):
            out.append(item)
        elif isinstance(item, str):
            out.append(parse_assignment(item))
        else:
            raise OverrideError(f"overrides: {item!r} must be a 'PATH=VALUE' string")
    return out


def _select(container: Any, step: str | int, steps: list[str | int], i: int, label: str) -> Any:
    """The child of ``container`` at ``step`` (OverrideError naming the path so far when there is none)."""
    here = _show(steps, i) or "the case"
    if isinstance(step, int):
        if not isinstance(container, list):
            raise OverrideError(f"{label}: {here} is not an array, it has no entry [{step}]")
        if not -len(container) <= step < len(container):
            raise OverrideError(f"{label}: {here} has {len(container)} entries, no [{step}] (entries count from 0)")
        return step
    if step.startswith("="):
        name = step[1:]
        if not isinstance(container, list) or not all(isinstance(e, dict) for e in container):
            raise OverrideError(f"{label}: {here} is not an array of tables ([[...]]), it has no entry named "
                                f"{name!r}")
        hits = [k for k, e in enumerate(container) if e.get("name") == name]
        if not hits:
            names = [str(e["name"]) for e in container if "name" in e]
            known = f"named: {', '.join(names)}" if names else "none has a name"
            shown = f"[[{here}]]" if i == 1 else here
            raise OverrideError(f"{label}: no {shown} named {name!r} ({known}; or select by position, "
                                f"{here}[0])")
        return hits[0]
    if not isinstance(container, dict):
        raise OverrideError(f"{label}: {here} is {_kind(container)}, it has no key {step!r}")
    return step


def _hint(key: str, node: dict) -> str:
    close = difflib.get_close_matches(key, [str(k) for k in node], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _kind(value: Any) -> str:
    if isinstance(value, list):
        return "an array (select an entry with [0]" + (" or [name])" if value and isinstance(value[0], dict) else ")")
    return f"a value ({value!r})"


def get_value(raw: Mapping[str, Any], path: str, label: str | None = None) -> Any:
    """The value at ``path`` in a parsed case file (OverrideError if there is none)."""
    label = label or f"key path {path!r}"
    steps = parse_path(path, label)
    node: Any = raw
    for i, step in enumerate(steps):
        at = _select(node, step, steps, i, label)
        if isinstance(at, str) and at not in node:
            raise OverrideError(f"{label}: {_show(steps, i + 1)} is not in the case file{_hint(at, node)} (its "
                                "default applies; give the value itself rather than a scale)")
        node = node[at]
    return node


def concrete_steps(raw: Mapping[str, Any], path: str) -> tuple[str | int, ...]:
    """The steps of ``path`` with names and negative indices resolved to positions in ``raw``.

    ``bc[ram].x`` and ``bc[1].x`` give the same steps when the second ``[[bc]]`` is named ram,
    as do ``v[-1]`` and ``v[1]`` of a two-entry array; steps past the file's keys stay as written.
    """
    steps = parse_path(path)
    node: Any = raw
    out: list[str | int] = []
    for i, step in enumerate(steps):
        try:
            at = _select(node, step, steps, i, path)
        except OverrideError:
            return (*out, *steps[i:])
        if isinstance(at, int) and at < 0:
            at += len(node)
        out.append(at)
        if isinstance(at, str) and (not isinstance(node, dict) or at not in node):
            return (*out, *steps[i + 1:])
        node = node[at]
    return tuple(out)


def _merge(target: dict, value: dict) -> None:
    for k, v in value.items():
        if isinstance(v, dict) and isinstance(target.get(k), dict):
            _merge(target[k], v)
        else:
            target[k] = copy.deepcopy(v)


def apply_overrides(raw: dict[str, Any], overrides: Sequence[Override]) -> dict[str, Any]:
    """Set each override's value in ``raw`` (a parsed case file, changed in place; also returned)."""
    for ov in overrides:
        steps = ov.steps
        node: Any = raw
        for i, step in enumerate(steps[:-1]):
            at = _select(node, step, steps, i, ov.label)
            if isinstance(at, str) and at not in node:
                if i > 0 or isinstance(steps[i + 1], int) or str(steps[i + 1]).startswith("="):
                    raise OverrideError(f"{ov.label}: {_show(steps, i + 1)} is not in the case file{_hint(at, node)} "
                                        "(only a key of a section, or a missing section, can be added)")
                node[at] = {}  # a section the file does not write, e.g. [checkpoint]
            node = node[at]
        last = steps[-1]
        at = _select(node, last, steps, len(steps) - 1, ov.label)
        if isinstance(at, str) and len(steps) == 1 and not isinstance(ov.value, dict):
            if isinstance(node.get(at), list):
                raise OverrideError(f"{ov.label}: {last!r} is an array of tables ([[{last}]]): set a key of one "
                                    f"entry ({last}[NAME].KEY=VALUE or {last}[0].KEY=VALUE)")
            raise OverrideError(f"{ov.label}: {last!r} is a section: set one of its keys ({last}.KEY=VALUE)")
        existing = node.get(at) if isinstance(at, str) else node[at]
        if isinstance(ov.value, dict) and isinstance(existing, dict):  # a section, a table, a [[bc]] entry
            _merge(existing, ov.value)
        else:
            node[at] = copy.deepcopy(ov.value)
    return raw


def format_value(value: Any) -> str:
    """A short TOML-like rendering of a value, for labels and tables."""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    if isinstance(value, list):
        inner = ", ".join(format_value(v) for v in value[:6])
        return f"[{inner}{', ...' if len(value) > 6 else ''}]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {format_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, str):
        return f'"{value}"'
    return str(value).lower() if isinstance(value, bool) else str(value)
