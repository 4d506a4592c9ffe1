"""A small declarative schema for TOML case files.

Each section is a table of :class:`Key` specifications. Validation fills in
defaults and raises :class:`CaseError` with one line that names the file, the
key and the bad value. Keys carry their SI unit in their name
(``conductivity_W_mK``, ``end_s``); an unknown key gets a did-you-mean hint.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from lmesim.core.errors import CaseError

__all__ = ["REQUIRED", "CaseError", "Key", "at_least", "in_range", "label", "non_negative", "one_of", "positive",
           "validate_table"]


@dataclass(frozen=True)
class Key:
    """Specification of one key.

    Parameters
    ----------
    kind : expected Python type(s) after TOML parsing
    default : value when absent (``REQUIRED`` when it must be given)
    check : returns an error text for a bad value, or None
    doc : one line for the documentation (with the unit)
    """

    kind: type | tuple[type, ...]
    default: Any
    doc: str
    check: Callable[[Any], str | None] | None = None


REQUIRED = object()


def positive(v: Any) -> str | None:
    return None if _all(v, lambda x: x > 0) else "must be > 0"


def non_negative(v: Any) -> str | None:
    return None if _all(v, lambda x: x >= 0) else "must be >= 0"


def one_of(*choices: str) -> Callable[[Any], str | None]:
    def check(v: Any) -> str | None:
        return None if v in choices else f"must be one of {', '.join(choices)}"
    return check


def in_range(lo: float, hi: float, closed: bool = False) -> Callable[[Any], str | None]:
    def check(v: Any) -> str | None:
        ok = _all(v, (lambda x: lo <= x <= hi) if closed else (lambda x: lo < x < hi))
        return None if ok else f"must be in {'[' if closed else '('}{lo}, {hi}{']' if closed else ')'}"
    return check


def at_least(lo: float) -> Callable[[Any], str | None]:
    def check(v: Any) -> str | None:
        return None if _all(v, lambda x: x >= lo) else f"must be >= {lo:g}"
    return check


def label(v: Any) -> str | None:
    """A name used in file contents and column names: non-empty, printable, no commas or colons."""
    if not isinstance(v, str):
        return None
    if not v.strip():
        return "must not be empty"
    if not v.isprintable() or any(c in v for c in ',:"'):
        return "must be printable text without commas, colons or quotes (it names history.csv columns)"
    if len(v) > 80:
        return "must be at most 80 characters"
    return None


def _all(v: Any, pred: Callable[[float], bool]) -> bool:
    if isinstance(v, list):
        return all(_all(x, pred) for x in v)
    if isinstance(v, Mapping):
        # a time table {times_s, values}: the check applies to its values (its shape is
        # checked where it is turned into a TimeFunction)
        values = v.get("values", [])
        return not isinstance(values, list) or all(_all(x, pred) for x in values
                                                    if isinstance(x, int | float) and not isinstance(x, bool))
    if isinstance(v, bool) or not isinstance(v, int | float):
        return True  # a wrong type is reported by the type check
    return bool(pred(v))


def _non_finite(v: Any) -> str | None:
    """Where a number, or any number inside a list or a table, is NaN or infinite: "" for ``v``
    itself, ``"[2].values[0]"`` for a nested one, None when every number is finite."""
    if isinstance(v, bool):
        return None
    if isinstance(v, float):
        return None if math.isfinite(v) else ""
    if isinstance(v, list):
        for i, x in enumerate(v):
            inner = _non_finite(x)
            if inner is not None:
                return f"[{i}]{inner}"
        return None
    if isinstance(v, Mapping):
        for k, x in v.items():
            inner = _non_finite(x)
            if inner is not None:
                return f".{k}{inner}"
    return None


#: Largest integer magnitude accepted (TOML integers are 64-bit signed).
MAX_INT = 2**63 - 1


def _too_large(v: Any) -> bool:
    """True when an integer, or any integer inside a list or a time table, exceeds 64 bits."""
    if isinstance(v, bool):
        return False
    if isinstance(v, int):
        return abs(v) > MAX_INT
    if isinstance(v, list):
        return any(_too_large(x) for x in v)
    if isinstance(v, Mapping):
        return any(_too_large(x) for x in v.values())
    return False


def _type_name(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    names = {bool: "true/false", int: "an integer", float: "a number", str: "a string",
             list: "a list", dict: "a table"}
    return " or ".join(names.get(k, k.__name__) for k in kinds)


def _matches(value: Any, kind: type | tuple[type, ...]) -> bool:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if isinstance(value, bool):
        return bool in kinds
    if isinstance(value, int) and float in kinds:
        return True
    return isinstance(value, kinds)


def validate_table(table: Mapping[str, Any], spec: Mapping[str, Key], where: str,
                   source: str, not_here: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Check ``table`` against ``spec``; returns a new dict with defaults filled in.

    where : the table's name for messages, e.g. "[material]"; source : the file name;
    not_here : {key: reason} for keys that exist elsewhere but do not apply here (an
    error that says why, rather than "unknown key")
    """
    if not isinstance(table, Mapping):
        raise CaseError(f"{source}: {where} must be a table")
    for key in table:
        if not_here and key in not_here:
            raise CaseError(f"{source}: {where} {key} does not apply here: {not_here[key]}")
        if key not in spec:
            hint = difflib.get_close_matches(key, list(spec), n=1, cutoff=0.5)
            extra = f" (did you mean {hint[0]!r}? units are SI and part of the key name)" if hint else (
                f" (allowed: {', '.join(sorted(spec))})")
            raise CaseError(f"{source}: unknown key {key!r} in {where}{extra}")
    out: dict[str, Any] = {}
    for key, ks in spec.items():
        if key not in table:
            if ks.default is REQUIRED:
                raise CaseError(f"{source}: missing key {key!r} in {where} ({ks.doc})")
            out[key] = ks.default
            continue
        value = table[key]
        if not _matches(value, ks.kind):
            raise CaseError(f"{source}: {where} {key} = {value!r} must be {_type_name(ks.kind)} ({ks.doc})")
        if _too_large(value):
            raise CaseError(f"{source}: {where} {key}: an integer is too large (beyond 64 bits) ({ks.doc})")
        bad = _non_finite(value)
        if bad is not None:
            at = f", at {key}{bad}" if bad else ""
            raise CaseError(f"{source}: {where} {key} = {value!r} must be finite (no nan or inf{at}) ({ks.doc})")
        if isinstance(value, int) and not isinstance(value, bool) and ks.kind is float:
            value = float(value)
        if isinstance(value, str) and value.strip() == "" and ks.default is REQUIRED:
            raise CaseError(f"{source}: {where} {key} is empty ({ks.doc})")
        if ks.check is not None:
            problem = ks.check(value)
            if problem:
                raise CaseError(f"{source}: {where} {key} = {value!r} {problem} ({ks.doc})")
        out[key] = value
    return out
