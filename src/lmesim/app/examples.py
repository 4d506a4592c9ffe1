"""The shipped example cases (``examples/*.toml``)."""

from __future__ import annotations

import os
import tomllib
from importlib import resources
from pathlib import Path


def examples_dir() -> Path:
    """Folder of the shipped examples: ``$LMESIM_EXAMPLES``, else the package data ``lmesim/examples``.

    The repository's top-level ``examples/`` is a link to the same folder, so an editable
    and a regular install list the same cases.
    """
    env = os.environ.get("LMESIM_EXAMPLES")
    if env:
        return Path(env)
    return Path(str(resources.files("lmesim") / "examples"))


def shipped_cases() -> list[tuple[str, Path, str]]:
    """(name, path, one-line description) of every shipped example, sorted by name."""
    out = []
    for path in sorted(examples_dir().glob("*.toml")):
        try:
            case = tomllib.loads(path.read_text()).get("case", {})
        except tomllib.TOMLDecodeError:
            case = {}
        out.append((path.stem, path, str(case.get("description", "")).strip().splitlines()[0:1]))
    return [(n, p, d[0] if d else "") for n, p, d in out]


def resolve(name_or_path: str) -> Path:
    """A case file path, or the shipped example of that name."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return path
    candidate = examples_dir() / f"{name_or_path}.toml"
    return candidate if candidate.exists() else path
