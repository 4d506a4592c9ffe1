"""A small declarative schema for TOML case files.

Each section is a table of :class:`Key` specifications. Validation fills in
defaults and raises :class:`CaseError` with one line that names the file, the
key and the bad value. Keys carry their SI unit in their name
(``conductivity_W_mK``, ``end_s``); an unknown key gets a did-you-mean hint.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from lmesim.core.errors import CaseError

__all__ = ["REQUIRED", "CaseError", "Key", "in_range", "non_negative", "one_of", "positive", "validate_table"]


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
        ok = lo <= v <= hi if closed else lo < v < hi
        return None if ok else f"must be in {'[' if closed else '('}{lo}, {hi}{']' if closed else ')'}"
    return check


def _all(v: Any, pred: Callable[[float], bool]) -> bool:
    if isinstance(v, list):
        return all(_all(x, pred) for x in v)
    if isinstance(v, Mapping):
        return True  # time tables are checked by their own constructor
    return bool(pred(v))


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
                   source: str) -> dict[str, Any]:
    """Check ``table`` against ``spec``; returns a new dict with defaults filled in.

    where : the table's name for messages, e.g. "[material]"; source : the file name
    """
    if not isinstance(table, Mapping):
        raise CaseError(f"{source}: {where} must be a table")
    for key in table:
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
        if isinstance(value, int) and not isinstance(value, bool) and ks.kind is float:
            value = float(value)
        if ks.check is not None:
            problem = ks.check(value)
            if problem:
                raise CaseError(f"{source}: {where} {key} = {value!r} {problem} ({ks.doc})")
        out[key] = value
    return out
