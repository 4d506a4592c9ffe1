"""Parallel efficiency of ``lmesim sweep``: a 4-variant sweep against its two longest variants back to back.

The sweep runs through ``lmesim.sweep`` (the path ``lmesim sweep`` takes: a Dask LocalCluster of
worker processes, one thread each on a 2-core machine). Each variant is then run alone through
``run_case`` on its ``case.toml`` (as ``lmesim run DIR/variants/v00N/case.toml`` would, with every
core), again in a process limited to one thread (as in a worker), and again pinned to one core with
everything it starts (``sched_setaffinity``: its plot process too, which a one-thread run otherwise
puts on the idle core: in a sweep on two cores there is no idle core). The wall time of the sweep is
compared with the two longest of each back to back: on two cores four variants are two rounds of
two, so against runs pinned to one core a ratio of 1 means the workers cost nothing, and against
runs on every core the ratio cannot be below one run's own speed-up on two cores.

Default case: the shipped weld at 4 x 16 divisions, cooling stopped below 1000 K (about 25 s a run),
over four rotation speeds. Run: ``python benchmarks/bench_sweep.py [--divisions 4 16]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import lmesim
from lmesim.app.examples import examples_dir
from lmesim.app.runner import run_case
from lmesim.app.sweep_cluster import thread_environment


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--divisions", type=int, nargs=2, default=(4, 16))
    parser.add_argument("--until-K", type=float, default=1000.0, help="end of the cooling phase (hottest point)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        sweep = root / "bench.toml"
        sweep.write_text(f"""[sweep]
name = "bench_sweep"
case = {json.dumps(str(examples_dir() / "rfw_p265gh.toml"))}
set = ["geometry.divisions=[{args.divisions[0]}, {args.divisions[1]}]",
       "phase[cooling].until_max_temperature_K={args.until_K}"]
metrics = ["upset_mm", "peak_temperature_K"]

[[parameter]]
name = "rotation_rpm"
keys = ["bc[weld].rotation_rpm.values[0]", "bc[weld].rotation_rpm.values[1]"]
values = [900.0, 1000.0, 1100.0, 1200.0]
""")
        started = time.perf_counter()
        records = lmesim.sweep(sweep, root / "sweep", progress=False)
        sweep_s = time.perf_counter() - started
        assert records.status == "completed", [r["message"] for r in records]
        alone, single, pinned = [], [], []
        for r in records:
            case = root / "sweep" / r["run_dir"] / "case.toml"
            swept = json.loads((root / "sweep" / r["run_dir"] / "summary.json").read_text())["metrics"]
            t0 = time.perf_counter()
            summary = run_case(case, root / "alone" / r["variant"], progress=False, plot_process=True)
            alone.append(time.perf_counter() - t0)
            # one thread, as in a worker: lmesim run in a process whose numba, OpenMP and MKL pools are one thread
            env = os.environ | thread_environment(1)
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "lmesim.app.cli", "run", str(case), "--out",
                            str(root / "single" / r["variant"]), "--no-progress"], env=env, check=True,
                           capture_output=True)
            single.append(time.perf_counter() - t0)
            one = json.loads((root / "single" / r["variant"] / "summary.json").read_text())["metrics"]
            # one core, as a worker has on a machine that runs as many workers as cores: the run and its plot
            # process share it
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "lmesim.app.cli", "run", str(case), "--out",
                            str(root / "pinned" / r["variant"]), "--no-progress"], env=env, check=True,
                           capture_output=True, preexec_fn=lambda: os.sched_setaffinity(0, {0}))
            pinned.append(time.perf_counter() - t0)
            core = json.loads((root / "pinned" / r["variant"] / "summary.json").read_text())["metrics"]
            print(f"  {r['variant']} rotation {r['rotation_rpm']:.0f} rpm: in the sweep {r['wall_time_s']:.1f} s "
                  f"(summary), alone {alone[-1]:.1f} s on every core, {single[-1]:.1f} s on one thread, "
                  f"{pinned[-1]:.1f} s pinned to one core; metrics equal bit for bit: "
                  f"{summary['metrics'] == swept} (every core), "
                  f"{one == swept} (one thread), {core == swept} (one core)")
    longest_two = sum(sorted(alone)[-2:])
    longest_two_single = sum(sorted(single)[-2:])
    longest_two_pinned = sum(sorted(pinned)[-2:])
    print(f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, load {os.getloadavg()[0]:.1f} after the runs")
    print(f"sweep of 4 variants: {sweep_s:.1f} s wall (cluster start, workers' imports and plots included)")
    print(f"the two longest alone, back to back: {longest_two:.1f} s; all four back to back: {sum(alone):.1f} s")
    print(f"ratio sweep / two longest = {sweep_s / longest_two:.3f} (target <= 1.2); "
          f"speed-up over four back to back = {sum(alone) / sweep_s:.2f}")
    print(f"one thread each: the two longest back to back {longest_two_single:.1f} s, ratio "
          f"{sweep_s / longest_two_single:.3f}; one run's speed-up on {os.cpu_count()} threads "
          f"{sum(single) / sum(alone):.2f}")
    print(f"pinned to one core each: the two longest back to back {longest_two_pinned:.1f} s, ratio "
          f"{sweep_s / longest_two_pinned:.3f} (the sweep's own parallel efficiency); one run's speed-up on "
          f"{os.cpu_count()} cores {sum(pinned) / sum(alone):.2f}")


if __name__ == "__main__":
    main()
