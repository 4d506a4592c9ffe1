"""The conduction plate through ``lmesim run`` against a scikit-fem P1 run writing the same outputs.

Run: ``.venv/bin/python benchmarks/bench_small_run.py [--repeat 5]`` (scikit-fem from the
``bench`` extra: ``pip install -e '.[bench]'``).

Both sides solve ``examples/conduction_plate.toml`` (the thesis's section 4.4 plate) with a
**constant** time step (``dt_s``; the example's graded start, ``dt_initial_s`` and
``growth``, is removed from a copy of the case file), backward Euler, on the same 30 x 10
grid, and each writes, from a fresh process:

* ``history.csv``: time, the four probe temperatures, the exact series at the probes, the
  largest and smallest temperature;
* VTU frames every ``field_every`` steps and at the last one: the nodal temperature on the
  triangles (``nodes_*.vtu``) and the temperature, heat flux and weight at the integration
  points (``points_*.vtu``, the 3 points per triangle that are lmesim's material points),
  with a ``.pvd`` series for each;
* two PNGs: the probe histories with the exact series, the final field (tripcolor,
  gouraud), with the same matplotlib object-API code and settings as ``lmesim.io.plots``.

lmesim runs as ``lmesim run CASE --out DIR --no-progress`` (the CLI, imports and numba
cache loading included); scikit-fem as ``python bench_small_run.py --skfem-worker ...``:
P1 triangles (``MeshTri.init_tensor``), ``rho c u v`` and ``k grad u . grad v`` assembled
by skfem, the Dirichlet edge x = 0 condensed out, the step matrix factorised once by
SuperLU, probes through ``Basis.probes``, matplotlib imported only for the plots. The two
alternate, ``--repeat`` times each; the table gives the best and the median wall time of
the whole process, and both runs' largest probe error against the exact series
(``lmesim.physics.analytic.slab_step_temperature``) over the steps after t = 0.
This script never lets ``src/`` import skfem: the worker is this file.

``--variants`` adds two lmesim runs that each undo one of the small-run measures of
issue 9: ``LMESIM_KERNELS=numba`` (the numba kernels and their start-up instead of the
numpy twins) and ``run_case`` called from ``python -c`` (plots drawn in process instead
of by the plot child that imports matplotlib while the run computes). Run the whole
script under ``taskset -c 0`` for the one-core figures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve()
EXAMPLE = HERE.parent.parent / "examples" / "conduction_plate.toml"


# -- the scikit-fem run (a separate process; imports only what it uses) -------------------
def skfem_worker(params: dict, out: Path) -> None:
    """The plate by scikit-fem P1, backward Euler with a constant step, writing the outputs into ``out``."""
    import numpy as np
    from scipy.sparse.linalg import splu
    from skfem import Basis, BilinearForm, ElementTriP1, MeshTri
    from skfem.helpers import dot, grad

    (x0, y0), (lx, ly) = params["origin_m"], params["size_m"]
    nx, ny = params["divisions"]
    rho, c, k = params["density"], params["heat_capacity"], params["conductivity"]
    t_init, t_imposed, dt, end = params["initial_K"], params["imposed_K"], params["dt_s"], params["end_s"]
    mesh = MeshTri.init_tensor(np.linspace(x0, x0 + lx, nx + 1), np.linspace(y0, y0 + ly, ny + 1))
    basis = Basis(mesh, ElementTriP1())  # 3-point rule: 3 integration points per triangle

    @BilinearForm
    def capacity(u, v, _):
        return rho * c * u * v

    @BilinearForm
    def conduction(u, v, _):
        return k * dot(grad(u), grad(v))

    m = capacity.assemble(basis).tocsr()
    a = (m / dt + conduction.assemble(basis)).tocsr()
    fixed = basis.get_dofs(lambda x: np.isclose(x[0], x0)).all()
    free = basis.complement_dofs(fixed)
    lu = splu(a[free][:, free].tocsc())
    m_free = m[free]
    temp = np.full(basis.N, t_init)
    temp[fixed] = t_imposed
    a_fixed = a[free][:, fixed] @ temp[fixed]  # constant Dirichlet values: their load once
    probes = basis.probes(np.array(params["probes"], dtype=float).T)
    # exact series at the probes (same 400 terms as lmesim's reference column): sin(k_n x) once
    alpha = k / (rho * c)
    n = np.arange(400)
    kn = (2 * n + 1) * np.pi / (2.0 * params["length_m"])
    sines = 4.0 / ((2 * n + 1) * np.pi) * np.sin(np.outer(np.array(params["probes"])[:, 0], kn))
    decay = -kn**2 * alpha

    steps = int(round(end / dt))
    every = params["field_every"]
    fields = out / "fields"
    fields.mkdir(parents=True)
    import meshio

    qx = basis.global_coordinates().value  # (2, elements, 3)
    qpoints = np.column_stack([qx[0].ravel(), qx[1].ravel(), np.zeros(qx[0].size)])
    qweight = basis.dx.ravel()
    vertices = np.arange(qpoints.shape[0])[:, None]
    nodes3 = np.column_stack([mesh.p.T, np.zeros(mesh.p.shape[1])])
    frames: list[tuple[float, int]] = []

    def frame(t: float, index: int) -> None:
        name = len(frames)
        field = basis.interpolate(temp)
        flux = -k * field.grad  # (2, elements, 3)
        flux3 = np.column_stack([flux[0].ravel(), flux[1].ravel(), np.zeros(qx[0].size)])
        meshio.write(fields / f"nodes_{name:05d}.vtu",
                     meshio.Mesh(nodes3, [("triangle", mesh.t.T)], point_data={"T_K": temp.copy()}))
        meshio.write(fields / f"points_{name:05d}.vtu",
                     meshio.Mesh(qpoints, [("vertex", vertices)],
                                 point_data={"T_K": field.value.ravel(), "heat_flux_W_m2": flux3,
                                             "weight_m3": qweight}))
        frames.append((t, name))
        for series in ("nodes", "points"):
            entries = "".join(f'    <DataSet timestep="{tt:.10g}" group="" part="0" file="{series}_{j:05d}.vtu"/>\n'
                              for tt, j in frames)
            (fields / f"{series}.pvd").write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" '
                                                  f'byte_order="LittleEndian">\n  <Collection>\n{entries}'
                                                  "  </Collection>\n</VTKFile>\n")

    rows = np.empty((steps + 1, 3 + 2 * len(params["probes"])))

    def record(index: int, t: float) -> None:
        at = probes @ temp
        exact = t_imposed + (t_init - t_imposed) * (sines @ np.exp(decay * t)) if t > 0 else np.full(len(at), t_init)
        rows[index] = [t, *at, *exact, temp.max(), temp.min()]

    record(0, 0.0)
    frame(0.0, 0)
    for index in range(1, steps + 1):
        t = index * dt
        temp[free] = lu.solve(m_free @ temp / dt - a_fixed)
        record(index, t)
        if index % every == 0 or index == steps:
            frame(t, index)
    names = [p for p in params["probe_names"]]
    header = ",".join(["time_s", *[f"T_K:{p}" for p in names], *[f"T_exact_K:{p}" for p in names], "T_max_K",
                       "T_min_K"])
    np.savetxt(out / "history.csv", rows, fmt="%.10g", delimiter=",", header=header, comments="")

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def subplots():
        fig = Figure(figsize=(7, 4.2), constrained_layout=True)
        FigureCanvasAgg(fig)
        return fig, fig.add_subplot()

    plots = out / "plots"
    plots.mkdir()
    fig, ax = subplots()
    cols = header.split(",")
    for j, name in enumerate(cols[1:-2], start=1):
        exact = "exact" in name
        ax.plot(rows[:, 0], rows[:, j], "--" if exact else "-", lw=1.2 if exact else 1.8, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("temperature [K]")
    ax.set_title("conduction_plate: probe temperatures")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(plots / "temperature_history.png", dpi=120)
    fig, ax = subplots()
    tpc = ax.tripcolor(mesh.p[0], mesh.p[1], mesh.t.T, temp, shading="gouraud", cmap="inferno")
    fig.colorbar(tpc, ax=ax, label="T [K]")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"conduction_plate: temperature at t = {steps * dt:g} s")
    fig.savefig(plots / "temperature_final.png", dpi=120)


# -- the comparison ------------------------------------------------------------------------
def _constant_step_case(text: str) -> str:
    """The example with its graded start removed: every step is dt_s."""
    keep = [line for line in text.splitlines() if not line.strip().startswith(("dt_initial_s", "growth"))]
    return "\n".join(keep) + "\n"


def _params(case: dict) -> dict:
    g, mat, ref = case["geometry"], case["material"], case["reference"]
    bc = case["bc"][0]
    assert bc["type"] == "temperature" and bc["region"] == "x_min" and len(case["bc"]) == 1
    return {"origin_m": g["origin_m"], "size_m": g["size_m"], "divisions": g["divisions"],
            "density": mat["density_kg_m3"], "heat_capacity": mat["heat_capacity_J_kgK"],
            "conductivity": mat["conductivity_W_mK"], "initial_K": case["initial"]["temperature_K"],
            "imposed_K": bc["value_K"], "dt_s": case["time"]["dt_s"], "end_s": case["time"]["end_s"],
            "length_m": ref["length_m"], "probes": [p["point"] for p in case["probe"]],
            "probe_names": [p["name"] for p in case["probe"]], "field_every": case["output"]["field_every"]}


def _timed(cmd: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _probe_error(history: Path, params: dict) -> tuple[float, int]:
    """Largest |T - exact| at the probes over the rows after t = 0 (K), and the number of rows."""
    import numpy as np

    from lmesim.physics.analytic import slab_step_temperature

    data = np.genfromtxt(history, delimiter=",", names=True)
    t = data["time_s"]
    alpha = params["conductivity"] / (params["density"] * params["heat_capacity"])
    worst = 0.0
    for name, point in zip(params["probe_names"], params["probes"], strict=True):
        exact = slab_step_temperature(point[0], t[1:], params["length_m"], alpha, params["initial_K"],
                                      params["imposed_K"])
        worst = max(worst, float(np.abs(data[f"T_K{name}"][1:] - exact).max()))  # genfromtxt drops ':'
    return worst, len(t)


def _outputs(root: Path) -> str:
    vtu = len(list((root / "fields").glob("*.vtu")))
    pvd = len(list((root / "fields").glob("*.pvd")))
    png = len(list((root / "plots").glob("*.png")))
    return f"{vtu} vtu, {pvd} pvd, {png} png"


def main() -> None:
    import tomllib

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=5, help="runs of each (alternating)")
    p.add_argument("--work", default="/tmp/lmesim_bench_small_run", help="scratch directory (replaced)")
    p.add_argument("--variants", action="store_true",
                   help="also lmesim with the numba kernels, and with the plots drawn in process")
    p.add_argument("--skfem-worker", nargs=2, metavar=("PARAMS_JSON", "OUT"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.skfem_worker:
        skfem_worker(json.loads(args.skfem_worker[0]), Path(args.skfem_worker[1]))
        return
    work = Path(args.work)
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    case_path = work / "conduction_plate_constant_dt.toml"
    case_path.write_text(_constant_step_case(EXAMPLE.read_text()))
    with open(case_path, "rb") as f:
        params = _params(tomllib.load(f))
    exe = Path(sys.executable).with_name("lmesim")
    lmesim_cmd = [str(exe)] if exe.is_file() else [sys.executable, "-m", "lmesim.app.cli"]
    env = {k: v for k, v in os.environ.items() if k != "LMESIM_KERNELS"}
    in_process = ("import sys, lmesim; s = lmesim.run_case(sys.argv[1], sys.argv[2], progress=False); "
                  "assert s['status'] == 'completed', s")

    def command(name: str, out: Path) -> tuple[list[str], dict]:
        if name == "scikit-fem":
            return [sys.executable, str(HERE), "--skfem-worker", json.dumps(params), str(out)], env
        if name == "lmesim, plots in process":
            return [sys.executable, "-c", in_process, str(case_path), str(out)], env
        cli = lmesim_cmd + ["run", str(case_path), "--out", str(out), "--no-progress"]
        return cli, (dict(env, LMESIM_KERNELS="numba") if name == "lmesim, numba kernels" else env)

    names = ["lmesim", "scikit-fem"] + (["lmesim, numba kernels", "lmesim, plots in process"] if args.variants else [])
    times: dict[str, list[float]] = {name: [] for name in names}
    for i in range(args.repeat):
        for name in times:
            cmd, run_env = command(name, work / f"{name}_{i}".replace(", ", "_").replace(" ", "_"))
            times[name].append(_timed(cmd, run_env))
    load = os.getloadavg()
    print(f"# conduction plate, constant dt = {params['dt_s']:g} s, {int(round(params['end_s'] / params['dt_s']))} "
          f"steps, grid {params['divisions']}; {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}; load average after: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print("| run | best wall [s] | median wall [s] | runs | max probe error [K] | history rows | outputs |")
    print("|---|---|---|---|---|---|---|")
    for name, ts in times.items():
        root = work / f"{name}_0".replace(", ", "_").replace(" ", "_")
        err, rows = _probe_error(root / "history.csv", params)
        print(f"| {name} | {min(ts):.3f} | {statistics.median(ts):.3f} | {len(ts)} | {err:.3f} | {rows} | "
              f"{_outputs(root)} |")
    ratio = min(times["lmesim"]) / min(times["scikit-fem"])
    print(f"lmesim / scikit-fem (best): {ratio:.2f}; (median): "
          f"{statistics.median(times['lmesim']) / statistics.median(times['scikit-fem']):.2f}")
    if (work / "lmesim_0" / "summary.json").is_file():
        s = json.loads((work / "lmesim_0" / "summary.json").read_text())
        print(f"lmesim summary: wall_time_s {s['wall_time_s']} (run directory open to summary), solve_time_s "
              f"{s['solve_time_s']}, steps {s['steps']}, frames {s['frames']}")


if __name__ == "__main__":
    main()
