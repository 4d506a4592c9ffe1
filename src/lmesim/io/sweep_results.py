"""A sweep's directory: ``sweep.json``, ``sweep.csv``, ``plots/`` and one run directory per variant.

Layout (docs/outputs.md, "Sweep directories")::

    DIR/.lmesim-sweep        marks the folder as a sweep directory (reusable by a later start)
    DIR/sweep.toml           the sweep file as given
    DIR/sweep.json           status, parameters, constraints, and one record per variant
    DIR/sweep.csv            one row per variant: the varied values, status, wall time, metrics
    DIR/plots/*.png          each metric against each parameter; maps over a two-parameter grid
    DIR/variants/v001/ ...   an ordinary run directory per variant (its case.toml reruns it alone)

``--out`` may name a new or empty folder, or an earlier sweep's directory (its completed
variants of the same case are kept); anything else is refused before anything is written.
``sweep.json`` and ``sweep.csv`` are rewritten atomically after every variant, so an
interrupted sweep's tables say which variants completed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any

from lmesim.io.results import OutputError, json_safe, write_atomic

MARKER = ".lmesim-sweep"


#: the names of the plots a sweep draws (io/sweep_plots.py): the ones removed before a start draws its own
PLOT_PATTERNS = ("metrics_vs_*.png", "window_*.png", "process_window.png")


def check_sweep_dir(root: str | Path) -> Path:
    """``--out`` of a sweep as a Path (OutputError if it is a file, a folder of other files, or cannot be made)."""
    if not isinstance(root, str | Path) or str(root).strip() == "":
        raise OutputError("--out is empty: name the sweep directory to write")
    path = Path(root)
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out {path}: is a file, not a directory")
    if path.is_dir():
        if any(path.iterdir()) and not (path / MARKER).is_file():
            raise OutputError(f"--out {path}: directory is not empty and is not an lmesim sweep directory (no "
                              f"{MARKER}); choose a new or empty directory")
        if not os.access(path, os.W_OK | os.X_OK):
            raise OutputError(f"--out {path}: the directory is not writable")
        return path
    probe = path.absolute().parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"--out {path}: {probe} is a file, not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"--out {path}: cannot create it in {probe} (not writable)")
    return path


def remove_plots(folder: Path) -> None:
    """Remove the sweep plots of an earlier start (only the names the sweep draws; other files stay)."""
    for pattern in PLOT_PATTERNS:
        for png in folder.glob(pattern):
            png.unlink(missing_ok=True)


def open_sweep_dir(root: Path, sweep_text: str) -> None:
    """Create the sweep directory with its marker and a copy of the sweep file."""
    (root / "variants").mkdir(parents=True, exist_ok=True)
    (root / "plots").mkdir(exist_ok=True)
    (root / MARKER).write_text("# an lmesim sweep directory: lmesim sweep --out here again continues it\n")
    write_atomic(root / "sweep.toml", sweep_text)


def write_tables(root: Path, document: dict[str, Any], rows: list[dict[str, Any]], columns: list[str]) -> None:
    """Write sweep.json (``document``) and sweep.csv (``rows`` in ``columns``), each atomically."""
    write_atomic(root / "sweep.json", json.dumps(json_safe(document), indent=2) + "\n")
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(columns)
    for row in rows:
        writer.writerow(["" if row.get(c) is None else _cell(row.get(c)) for c in columns])
    write_atomic(root / "sweep.csv", text.getvalue())


def _cell(value: Any) -> Any:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    if isinstance(value, list | dict):
        return json.dumps(value)
    return value


def read_summary(run_dir: Path) -> dict[str, Any] | None:
    """A variant's summary.json, or None when it has none (never run, or stopped before it was written)."""
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return summary if isinstance(summary, dict) else None
