"""PNG plots of a run (matplotlib's object API with the Agg canvas).

No pyplot: drawing a plot never switches the caller's matplotlib backend, and this
module is imported only when plots are written. Text that comes from a case file
(case, probe and variant names) is shown literally: ``$`` does not start mathtext.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from lmesim.core.outputs import PlotRequest


def _literal(text: str) -> str:
    """Text shown as typed (no mathtext from a user's ``$``)."""
    return str(text).replace("$", r"\$")


def _subplots() -> tuple[Figure, Any]:
    fig = Figure(figsize=(7, 4.2), constrained_layout=True)
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def render(request: PlotRequest, folder: Path) -> Path:
    """Draw one :class:`PlotRequest` into ``folder``; returns the PNG's path."""
    path = Path(folder) / request.filename
    {"history": plot_history, "field": plot_field, "profile": plot_profile,
     "curves": plot_curves}[request.kind](path, **request.args)
    return path


def plot_history(path: Path, columns: list[str], history: np.ndarray, ylabel: str,
                 title: str) -> None:
    """Every history column against time; ``*_exact_*`` columns dashed."""
    fig, ax = _subplots()
    t = history[:, 0]
    for j, name in enumerate(columns[1:], start=1):
        exact = "exact" in name
        ax.plot(t, history[:, j], "--" if exact else "-", lw=1.2 if exact else 1.8, label=_literal(name))
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(_literal(title))
    ax.grid(alpha=0.3)
    if len(columns) > 1:
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)


def plot_field(path: Path, nodes: np.ndarray, simplices: np.ndarray, values: np.ndarray,
               label: str, title: str, displaced: np.ndarray | None = None,
               axis_names: tuple[str, str] = ("x [m]", "y [m]")) -> None:
    """Filled contours of a nodal field on the triangulation (2D bodies)."""
    xy = nodes if displaced is None else displaced
    fig, ax = _subplots()
    tpc = ax.tripcolor(xy[:, 0], xy[:, 1], simplices, values, shading="gouraud", cmap="inferno")
    fig.colorbar(tpc, ax=ax, label=label)
    if displaced is not None:
        ax.triplot(nodes[:, 0], nodes[:, 1], simplices, color="0.6", lw=0.3)
    ax.set_aspect("equal")
    ax.set_xlabel(axis_names[0])
    ax.set_ylabel(axis_names[1])
    ax.set_title(_literal(title))
    fig.savefig(path, dpi=120)


def plot_profile(path: Path, x: np.ndarray, values: np.ndarray, label: str, title: str) -> None:
    """A 1D field along x."""
    order = np.argsort(x)
    fig, ax = _subplots()
    ax.plot(x[order], values[order], "-o", ms=2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel(label)
    ax.set_title(_literal(title))
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=120)


def plot_curves(path: Path, curves: list[tuple[str, np.ndarray, np.ndarray]],
                references: list[tuple[str, np.ndarray, np.ndarray]], xlabel: str, ylabel: str,
                title: str) -> None:
    """Labelled (x, y) curves, solid; reference curves dashed on top."""
    fig, ax = _subplots()
    for label, x, y in curves:
        ax.plot(x, y, "-", lw=1.8, label=_literal(label))
    for label, x, y in references:
        ax.plot(x, y, "--", lw=1.0, color="k", alpha=0.7, label=_literal(label))
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(_literal(title))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
