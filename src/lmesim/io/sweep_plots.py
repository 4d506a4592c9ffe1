"""The plots of a parameter sweep: each metric against each parameter, and maps over a two-parameter grid.

Written by :func:`render_sweep_plots` into a sweep's ``plots/`` folder (:mod:`lmesim.io.sweep_results`):

* ``metrics_vs_<parameter>.png``: one panel per metric, the metric against that parameter; acceptable variants
  as filled markers, not acceptable ones hollow, each constraint's bound a dashed line;
* ``window_<metric>.png`` (a two-parameter grid only): the metric over the grid, each cell annotated, the
  acceptable cells outlined;
* ``process_window.png`` (a two-parameter grid with constraints): acceptable cells green, the others red, missing
  ones hatched, and where each constraint's metric crosses its bound.

Variants that did not complete are drawn as missing, never as 0; a plot with nothing to draw is not written.
Parameters whose values are not all numbers (a material name) are placed at 0, 1, ... with their values as ticks.
"""

from __future__ import annotations

import logging
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

#: the columns of a sweep's records that are not metrics
BOOKKEEPING = frozenset({"variant", "status", "wall_time_s", "steps", "acceptable", "reused", "message", "run_dir"})
DPI = 120
#: grids with more cells than this get no value written in each cell
MAX_ANNOTATED = 400


def file_stem(name: str) -> str:
    """``name`` fit for a file name: every character outside ``[A-Za-z0-9_.-]`` replaced by ``_``."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", str(name))


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool | np.bool_)


def _number(value: Any) -> float:
    """``value`` as a finite float (True/False as 1/0), NaN for anything else (None, text, inf)."""
    if isinstance(value, bool | np.bool_):
        return float(value)
    if _is_number(value) and math.isfinite(float(value)):
        return float(value)
    return math.nan


def _same(a: Any, b: Any) -> bool:
    if _is_number(a) and _is_number(b):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def _index(values: list[Any], value: Any) -> int | None:
    return next((i for i, v in enumerate(values) if _same(v, value)), None)


def _text(value: Any) -> str:
    return f"{float(value):g}" if _is_number(value) else str(value)


def _significant(value: float) -> str:
    """``value`` to 3 significant digits, without an exponent between 1e-3 and 1e6; "–" for NaN."""
    if math.isnan(value):
        return "–"
    if value == 0.0 or not 1e-3 <= abs(value) < 1e6:
        return f"{value:.3g}"
    rounded = float(f"{value:.3g}")
    return f"{rounded:.{max(2 - math.floor(math.log10(abs(rounded))), 0)}f}"


def _label(parameter: dict) -> str:
    unit = parameter.get("unit") or ""
    return f"{parameter['name']} ({unit})" if unit else str(parameter["name"])


def _positions(values: list[Any]) -> tuple[np.ndarray, list[str] | None]:
    """Where a parameter's values lie on an axis: the numbers themselves, else 0, 1, ... and their tick labels."""
    if values and all(_is_number(v) and math.isfinite(float(v)) for v in values):
        return np.array([float(v) for v in values]), None
    return np.arange(len(values), dtype=float), [_text(v) for v in values]


def _edges(centres: np.ndarray) -> np.ndarray:
    """The cell edges half-way between sorted ``centres`` (the outer cells as wide as their neighbours)."""
    if centres.size == 1:
        half = 0.5 * abs(centres[0]) or 0.5
        return np.array([centres[0] - half, centres[0] + half])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2.0 * centres[0] - mid[0]], mid, [2.0 * centres[-1] - mid[-1]]])


def _cells(parameters: list[dict], records: list[dict]) -> list[tuple[tuple[int, int], dict]]:
    """((row, column), record) of each record of a two-parameter grid: the column indexes the first parameter's
    values, the row the second's; a record whose values are not found takes its place in the product order."""
    xs, ys = list(parameters[0]["values"]), list(parameters[1]["values"])
    full = len(records) == len(xs) * len(ys)
    out = []
    for k, record in enumerate(records):
        ix, iy = _index(xs, record.get(parameters[0]["name"])), _index(ys, record.get(parameters[1]["name"]))
        if (ix is None or iy is None) and full:
            ix, iy = divmod(k, len(ys))
        if ix is not None and iy is not None:
            out.append(((iy, ix), record))
    return out


def grid_table(parameters: list[dict], records: list[dict], name: str) -> np.ndarray:
    """A column of the completed records over a two-parameter grid.

    Parameters
    ----------
    parameters : the two parameters (``name``, ``values``); the first runs along the columns, the second the rows
    records : the sweep's records
    name : a metric, or ``acceptable`` (True as 1, False as 0)

    Returns
    -------
    (n_y, n_x) values in the order of the parameters' values; NaN where missing (not completed, no number)
    """
    table = np.full((len(parameters[1]["values"]), len(parameters[0]["values"])), np.nan)
    for (iy, ix), record in _cells(parameters, records):
        if record.get("status") == "completed":
            table[iy, ix] = _number(record.get(name))
    return table


def acceptable_outline(mask: np.ndarray, x_edges: np.ndarray, y_edges: np.ndarray) -> list[tuple[tuple[float, float],
                                                                                                  tuple[float, float]]]:
    """The boundary of the True cells of ``mask`` (n_y, n_x): the cell sides ((x0, y0), (x1, y1)) between a True
    cell and a cell that is not True or the grid's edge."""
    m = np.pad(np.asarray(mask, dtype=bool), 1)
    segments = []
    for iy, ix in np.argwhere(m[1:-1, 1:-1]):
        x0, x1, y0, y1 = (float(v) for v in (x_edges[ix], x_edges[ix + 1], y_edges[iy], y_edges[iy + 1]))
        if not m[iy, ix + 1]:
            segments.append(((x0, y0), (x1, y0)))
        if not m[iy + 2, ix + 1]:
            segments.append(((x0, y1), (x1, y1)))
        if not m[iy + 1, ix]:
            segments.append(((x0, y0), (x0, y1)))
        if not m[iy + 1, ix + 2]:
            segments.append(((x1, y0), (x1, y1)))
    return segments


def _figure(size: tuple[float, float]) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(min(size[0], 18.0), min(size[1], 18.0)), constrained_layout=True)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, folder: Path, stem: str, used: set[str]) -> Path:
    name, n = stem, 2
    while name in used:  # two names that sanitize alike
        name, n = f"{stem}_{n}", n + 1
    used.add(name)
    path = folder / f"{name}.png"
    fig.savefig(path, dpi=DPI)
    fig.clear()
    return path


def _bounds(constraints: list[dict], metric: str) -> list[tuple[float, str]]:
    return [(float(c["bound"]), str(c.get("text") or f"{metric} {c.get('op', '')} {c['bound']}"))
            for c in constraints if c.get("metric") == metric and math.isfinite(_number(c.get("bound")))]


def _holds(op: str, values: np.ndarray, bound: float) -> np.ndarray:
    """Where ``values op bound`` holds (op one of <, <=, >, >=)."""
    return {"<": values < bound, "<=": values <= bound, ">": values > bound}.get(op, values >= bound)


def _metrics_vs(parameters: list[dict], k: int, records: list[dict], metrics: list[str], constraints: list[dict],
                combine: str, folder: Path, used: set[str]) -> Path | None:
    """``metrics_vs_<parameter k>.png``; None when no metric has a value."""
    p = parameters[k]
    pos, ticks = _positions(list(p["values"]))
    completed = [r for r in records if r.get("status") == "completed"]
    shown = [m for m in metrics if any(math.isfinite(_number(r.get(m))) for r in completed)]
    if not shown:
        return None
    missing = len(records) - len(completed)
    if combine == "grid" and len(parameters) == 2:
        other = parameters[1 - k]
        groups = [(f"{other['name']} = {_text(v)} {other.get('unit') or ''}".strip(),
                   [r for r in completed if _same(r.get(other["name"]), v)]) for v in other["values"]]
    else:
        groups = [(None, completed)]
    joined = not (combine == "grid" and len(parameters) > 2)
    cols = min(3, len(shown))
    rows = math.ceil(len(shown) / cols)
    fig = _figure((4.3 * cols, 3.4 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, metric in zip(axes.flat, shown, strict=False):
        for g, (label, group) in enumerate(groups):
            points = []
            for r in group:
                i = _index(list(p["values"]), r.get(p["name"]))
                y = _number(r.get(metric))
                if i is not None and math.isfinite(y):
                    points.append((pos[i], y, r.get("acceptable") is not False))
            if not points:
                continue
            points.sort(key=lambda t: t[0])
            x, y, ok = (np.array(v) for v in zip(*points, strict=True))
            colour = f"C{g % 10}"
            if joined:
                ax.plot(x, y, "-", color=colour, linewidth=1.2, label=label)
            ax.scatter(x[ok], y[ok], color=colour, s=30, zorder=3)
            ax.scatter(x[~ok], y[~ok], facecolors="none", edgecolors=colour, s=30, zorder=3)
        for bound, text in _bounds(constraints, metric):
            ax.axhline(bound, linestyle="--", color="0.3", linewidth=1.0, label=text)
        ax.set_title(metric + (f"  ({missing} not completed)" if missing else ""), fontsize=9)
        ax.set_xlabel(_label(p))
        ax.set_ylabel(metric)
        if ticks is not None:
            ax.set_xticks(pos, ticks)
        if 0 < len(ax.get_legend_handles_labels()[0]) <= 16:
            ax.legend(fontsize=7)
    for ax in axes.flat[len(shown):]:
        ax.set_visible(False)
    rejected = any(r.get("acceptable") is False for r in completed)
    fig.suptitle(f"metrics against {p['name']}" + ("  (filled: acceptable, hollow: not acceptable)" if rejected
                                                    else ""), fontsize=10)
    return _save(fig, folder, f"metrics_vs_{file_stem(p['name'])}", used)


def _grid_axes(ax: Any, parameters: list[dict], axes: list[tuple[np.ndarray, list[str] | None]]) -> None:
    for (centres, ticks), parameter, set_label, set_ticks in zip(
            axes, parameters, (ax.set_xlabel, ax.set_ylabel), (ax.set_xticks, ax.set_yticks), strict=True):
        set_label(_label(parameter))
        if ticks is not None:
            set_ticks(centres, ticks)
        elif centres.size <= 12:
            set_ticks(centres, [f"{v:g}" for v in centres])


def _grid_maps(parameters: list[dict], records: list[dict], metrics: list[str], constraints: list[dict],
               folder: Path, used: set[str]) -> list[Path]:
    """``window_<metric>.png`` for each metric with a value, and ``process_window.png`` when there are constraints."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    (px, tx), (py, ty) = _positions(list(parameters[0]["values"])), _positions(list(parameters[1]["values"]))
    ox, oy = np.argsort(px, kind="stable"), np.argsort(py, kind="stable")
    xc, yc = px[ox], py[oy]
    xe, ye = _edges(xc), _edges(yc)
    axes = [(xc, None if tx is None else [tx[i] for i in ox]), (yc, None if ty is None else [ty[i] for i in oy])]

    def table(name: str) -> np.ndarray:
        return grid_table(parameters, records, name)[np.ix_(oy, ox)]

    accepted = table("acceptable")
    outline = acceptable_outline(accepted == 1.0, xe, ye)
    annotate = xc.size * yc.size <= MAX_ANNOTATED
    size = (min(max(6.0, 0.9 * xc.size + 3.0), 16.0), min(max(4.5, 0.6 * yc.size + 2.5), 14.0))
    out = []
    for metric in metrics:
        values = table(metric)
        if not np.isfinite(values).any():
            continue
        fig = _figure(size)
        ax = fig.subplots()
        mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(values), cmap="viridis", shading="flat")
        fig.colorbar(mesh, ax=ax, label=metric)
        for (j, i), v in np.ndenumerate(values):
            if annotate:
                ax.text(xc[i], yc[j], _significant(v), ha="center", va="center", fontsize=8,
                        bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "alpha": 0.6, "linewidth": 0})
        if outline:
            ax.add_collection(LineCollection(outline, colors="red", linewidths=3.0, clip_on=False))
        _grid_axes(ax, parameters, axes)
        ax.set_title(f"{metric} over the grid" + ("  (red outline: acceptable)" if outline else ""), fontsize=10)
        out.append(_save(fig, folder, f"window_{file_stem(metric)}", used))
    if not constraints or not np.isfinite(accepted).any():
        return out
    names = np.full(accepted.shape, "", dtype=object)
    rank_x, rank_y = np.argsort(ox), np.argsort(oy)
    for (iy, ix), record in _cells(parameters, records):
        names[rank_y[iy], rank_x[ix]] = str(record.get("variant", ""))
    fig = _figure(size)
    ax = fig.subplots()
    ax.pcolormesh(xe, ye, np.ma.masked_invalid(accepted), cmap=ListedColormap(["#e58a8a", "#8fd18f"]), vmin=0.0,
                  vmax=1.0, shading="flat")
    for (j, i), v in np.ndenumerate(accepted):
        if math.isnan(v):
            ax.add_patch(Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j], fill=False, hatch="//",
                                   edgecolor="0.6", linewidth=0.0))
        if annotate and names[j, i]:
            ax.text(xc[i], yc[j], names[j, i], ha="center", va="center", fontsize=8)
    handles = [Patch(facecolor="#8fd18f", label="acceptable"), Patch(facecolor="#e58a8a", label="not acceptable"),
               Patch(facecolor="white", edgecolor="0.6", hatch="//", label="missing")]
    for n, c in enumerate(constraints):
        for bound, text in _bounds([c], str(c.get("metric"))):
            values = table(str(c.get("metric")))
            finite = values[np.isfinite(values)]
            if min(values.shape) < 2 or finite.size < 3 or not finite.min() < bound < finite.max():
                if finite.size:  # no boundary inside the grid: say whether it holds everywhere or nowhere
                    held = _holds(str(c.get("op")), finite, bound)
                    verdict = "held by every run" if held.all() else "held by no run" if not held.any() else ""
                    if verdict:
                        handles.append(Line2D([], [], color="none", label=f"{text}: {verdict}"))
                continue
            colour = f"C{n % 10}"
            lines = ax.contour(xc, yc, np.ma.masked_invalid(values), levels=[bound], colors=[colour], linewidths=2.0)
            ax.clabel(lines, fmt=lambda _v, t=text: t, fontsize=7)
            handles.append(Line2D([], [], color=colour, linewidth=2.0, label=text))
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    _grid_axes(ax, parameters, axes)
    ok = int(np.nansum(accepted == 1.0))
    ax.set_title(f"process window: {ok} of {int(np.isfinite(accepted).sum())} completed runs acceptable", fontsize=10)
    out.append(_save(fig, folder, "process_window", used))
    return out


def render_sweep_plots(parameters: list[dict], records: list[dict], metrics: list[str],
                       constraints: list[dict], combine: str, folder: Path) -> list[Path]:
    """Draw a sweep's plots into ``folder``.

    Parameters
    ----------
    parameters : ``{"name", "unit", "values"}`` of each varied parameter, in the sweep's order
    records : one row of ``sweep.csv`` per variant: ``variant``, each parameter's value, ``status``, each metric
        (a number, or None where the variant did not complete), ``acceptable`` (True, False, None: unknown)
    metrics : the metrics to plot; empty: every numeric column of the completed records but the parameters and
        :data:`BOOKKEEPING`
    constraints : ``{"metric", "op", "bound", "text"}`` of each constraint; may be empty
    combine : ``grid`` (the records are the product of the parameters' values) or ``list``
    folder : an existing directory

    Returns
    -------
    The PNG files written: ``metrics_vs_<parameter>.png`` per parameter; for a grid of two parameters also
    ``window_<metric>.png`` per metric and, with constraints, ``process_window.png``. A plot with no value to draw
    is not written.
    """
    folder = Path(folder)
    if not parameters or not records:
        return []
    names = {str(p["name"]) for p in parameters}
    if not metrics:
        metrics = list(dict.fromkeys(key for r in records if r.get("status") == "completed" for key, v in r.items()
                                     if key not in BOOKKEEPING and key not in names and _is_number(v)))
    used: set[str] = set()
    paths = [path for k in range(len(parameters))
             if (path := _metrics_vs(parameters, k, records, metrics, constraints, combine, folder, used)) is not None]
    if combine == "grid" and len(parameters) == 2:
        paths += _grid_maps(parameters, records, metrics, constraints, folder, used)
    log.debug("sweep plots: %d written to %s", len(paths), folder)
    return paths
