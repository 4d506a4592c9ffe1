"""A validated case: the sections of a case file after the schema has filled defaults.

The loader (``lmesim.io.case``) builds it; analyses read it. It lives in the core
layer so that analyses depend on it without depending on the loader.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lmesim.core.errors import CaseError
from lmesim.core.timefunctions import TimeFunction


@dataclass
class Case:
    """A validated case: one dict per section, plus the ``[[bc]]``, ``[[probe]]`` and ``[[variant]]`` lists.

    Attributes
    ----------
    path : the case file
    sections : {section name: {key: value}} with defaults filled in
    given : {section name: set of keys the file gave} (to tell defaults from choices)
    raw : the parsed file after the overrides; overrides : (key path, value) applied
    """

    path: Path
    sections: dict[str, dict[str, Any]]
    bcs: list[dict[str, Any]] = field(default_factory=list)
    probes: list[dict[str, Any]] = field(default_factory=list)
    variants: list[dict[str, Any]] = field(default_factory=list)
    #: the other arrays of tables an analysis declares (e.g. ``[[phase]]``), by name
    arrays: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    given: dict[str, set[str]] = field(default_factory=dict)
    #: the parsed case file after the overrides (what ``case.toml`` of the run directory holds)
    raw: dict[str, Any] = field(default_factory=dict)
    #: the overrides applied, as (key path, value) in the order given
    overrides: list[tuple[str, Any]] = field(default_factory=list)
    #: how messages name each override (``--set PATH=VALUE``, ``override 'PATH'``), in the same order
    override_labels: list[str] = field(default_factory=list)

    def __getitem__(self, name: str) -> dict[str, Any]:
        return self.sections[name]

    def get(self, name: str) -> dict[str, Any]:
        """The section, or an empty dict when the analysis has no such section."""
        return self.sections.get(name, {})

    @property
    def analysis(self) -> str:
        return self.sections["case"]["analysis"]

    @property
    def name(self) -> str:
        return self.sections["case"]["name"]

    @property
    def src(self) -> str:
        """The case file's name, for messages."""
        return str(self.path)

    def error(self, message: str) -> CaseError:
        """A CaseError whose one line starts with the case file's name."""
        return CaseError(f"{self.src}: {message}")


def time_value(v: Any, where: str, src: str) -> float | TimeFunction:
    """A number, or a :class:`TimeFunction` from a ``{times_s, values}`` table (CaseError if malformed)."""
    if isinstance(v, dict):
        if set(v) != {"times_s", "values"}:
            raise CaseError(f"{src}: {where}: a time table needs exactly the keys times_s and values")
        try:
            return TimeFunction.from_lists(v["times_s"], v["values"])
        except (TypeError, ValueError) as exc:
            raise CaseError(f"{src}: {where}: {exc}") from None
    return float(v)
