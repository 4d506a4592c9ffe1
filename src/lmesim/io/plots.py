"""PNG plots of a run (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_history(path: Path, columns: list[str], history: np.ndarray, ylabel: str,
                 title: str) -> None:
    """Every history column against time; ``*_exact_*`` columns dashed."""
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    t = history[:, 0]
    for j, name in enumerate(columns[1:], start=1):
        exact = "exact" in name
        ax.plot(t, history[:, j], "--" if exact else "-", lw=1.2 if exact else 1.8, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if len(columns) > 1:
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_field(path: Path, nodes: np.ndarray, simplices: np.ndarray, values: np.ndarray,
               label: str, title: str, displaced: np.ndarray | None = None,
               axis_names: tuple[str, str] = ("x [m]", "y [m]")) -> None:
    """Filled contours of a nodal field on the triangulation (2D bodies)."""
    xy = nodes if displaced is None else displaced
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    tpc = ax.tripcolor(xy[:, 0], xy[:, 1], simplices, values, shading="gouraud", cmap="inferno")
    fig.colorbar(tpc, ax=ax, label=label)
    if displaced is not None:
        ax.triplot(nodes[:, 0], nodes[:, 1], simplices, color="0.6", lw=0.3)
    ax.set_aspect("equal")
    ax.set_xlabel(axis_names[0])
    ax.set_ylabel(axis_names[1])
    ax.set_title(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_profile(path: Path, x: np.ndarray, values: np.ndarray, label: str, title: str) -> None:
    """A 1D field along x."""
    order = np.argsort(x)
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    ax.plot(x[order], values[order], "-o", ms=2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel(label)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_curves(path: Path, curves: list[tuple[str, np.ndarray, np.ndarray]],
                references: list[tuple[str, np.ndarray, np.ndarray]], xlabel: str, ylabel: str,
                title: str) -> None:
    """Labelled (x, y) curves, solid; reference curves dashed on top."""
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    for label, x, y in curves:
        ax.plot(x, y, "-", lw=1.8, label=label)
    for label, x, y in references:
        ax.plot(x, y, "--", lw=1.0, color="k", alpha=0.7, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
