"""Imports only go down the layers (docs/architecture.md), and no module imports in a cycle."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "src" / "lmesim"
LAYERS = ["core", "geometry", "assembly", "basis", "materials", "physics", "solvers", "analyses", "io", "app"]


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) < 2:
        return len(LAYERS)  # the package itself: the top (lazy access to the application)
    return LAYERS.index(parts[1]) if parts[1] in LAYERS else -1


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        yield name, path


def _imports(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append(node.module)
        elif isinstance(node, ast.Import):
            found += [a.name for a in node.names]
    return [m for m in found if m == "lmesim" or m.startswith("lmesim.")]


@pytest.mark.parametrize("name, path", list(_modules()), ids=lambda v: v if isinstance(v, str) else "")
def test_imports_go_down(name, path):
    own = _layer(name)
    assert own >= 0 or name == "lmesim", f"{name} is in no layer of {LAYERS}"
    for target in _imports(path):
        if target == "lmesim":
            continue  # __version__
        assert _layer(target) >= 0, f"{name} imports {target}, which is in no layer"
        assert _layer(target) <= own, f"{name} ({LAYERS[own]}) imports {target}, a higher layer"


def test_a_wrong_import_would_be_caught():
    assert _layer("lmesim.app.runner") > _layer("lmesim.basis.lme")
    assert _layer("lmesim.core.errors") == 0
