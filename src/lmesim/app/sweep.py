"""``lmesim sweep``: the variants of a sweep file, run on Dask, collected into one table and plots.

:func:`run_sweep` validates the sweep file and every variant's case (nothing is written
on bad input), skips the variants an earlier start of the same sweep directory completed
with the same case (``case_hash`` of their summary.json), runs the others as Dask tasks
(:mod:`lmesim.app.sweep_cluster`), each an ordinary ``run_case`` into
``DIR/variants/NAME``, and records every variant as it finishes: a failed, diverged or
refused variant is recorded with its reason and the sweep goes on. A worker that dies
(killed, out of memory) loses the variant it held: the scheduler runs it again on another
worker, up to Dask's ``allowed-failures``, and a later start completes what is left.
Ctrl-C or SIGTERM cancels the remaining variants and writes the tables of what finished.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import re
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from lmesim import __version__
from lmesim.app.sweep_spec import RESERVED_NAMES, Sweep, Variant, load_sweep
from lmesim.core.errors import InputError
from lmesim.io.case import toml_value
from lmesim.io.checkpoint import case_hash
from lmesim.io.keypaths import Override, normalise_overrides
from lmesim.io.results import OutputError
from lmesim.io.sweep_results import check_sweep_dir, open_sweep_dir, read_summary, remove_plots, write_tables

log = logging.getLogger(__name__)

#: statuses of a variant record: completed (now or by an earlier start: reused = true), failed
#: (the solver; its run directory keeps what was computed), interrupted, invalid (its case was
#: refused while prepared), error (an unexpected exception), lost (its workers died),
#: not_run (the sweep stopped first), planned (--dry-run)
STATUSES = ("completed", "failed", "interrupted", "invalid", "error", "lost", "not_run", "planned")


class SweepRecords(list):
    """The records of a sweep (one dict per variant, as the rows of sweep.csv), with the sweep's status.

    Attributes
    ----------
    status : "completed" (every variant has a final record), "interrupted" or "planned"
    out : the sweep directory (None for a dry run)
    sweep : the validated :class:`~lmesim.app.sweep_spec.Sweep`
    """

    def __init__(self, rows: list[dict[str, Any]], status: str, out: Path | None, sweep: Sweep):
        super().__init__(rows)
        self.status, self.out, self.sweep = status, out, sweep

    def to_frame(self) -> Any:
        """The records as a pandas DataFrame (ImportError where pandas is not installed)."""
        import pandas

        return pandas.DataFrame(list(self))


def run_variant(case_path: str, out: str, overrides: list[Override], threads: int,
                digest: str | None = None) -> dict[str, Any]:
    """One variant, in a Dask worker: ``run_case`` into ``out`` with ``threads`` threads; a small summary.

    Never raises for a bad or failing run: the status says what happened (``invalid`` for
    an input error, ``error`` for anything unexpected), so the sweep records it and goes on.
    With ``digest`` (the variant's case hash), a run that ``out`` already holds completed for
    that case and this lmesim version is read back, not run again: Dask reruns a task whose
    worker died after the run finished but before its result reached the scheduler.
    """
    if digest is not None:
        done = read_summary(Path(out))
        if (done and done.get("status") == "completed" and done.get("case_hash") == digest
                and done.get("lmesim_version") == __version__):
            return _kept_fields(done) | {"worker_pid": os.getpid()}
    from lmesim.app.sweep_cluster import thread_environment

    for name, value in thread_environment(threads).items():
        os.environ[name] = value  # before numba or MKL start their pools (a scheduler's workers get no env)
    started = time.perf_counter()
    try:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        from lmesim.app.runner import run_case

        summary = run_case(case_path, out, overrides, progress=False)
    except InputError as exc:
        return {"status": "invalid", "message": str(exc), "wall_time_s": round(time.perf_counter() - started, 3)}
    except Exception as exc:  # noqa: BLE001 - a variant's own failure must not stop the sweep
        return {"status": "error", "message": f"{type(exc).__name__}: {exc}",
                "wall_time_s": round(time.perf_counter() - started, 3)}
    return _kept_fields(summary) | {"worker_pid": os.getpid()}


def _kept_fields(summary: dict[str, Any]) -> dict[str, Any]:
    """What a variant's record takes from its summary, as summary.json holds it (plain numbers, NaN as None)."""
    keep = ("status", "message", "wall_time_s", "steps", "metrics", "case_hash", "warnings", "end_time_s",
            "last_time_s", "lmesim_version")
    return json.loads(json.dumps({k: summary.get(k) for k in keep}, default=_number))


def _number(value: Any) -> Any:
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not a summary value")


def _record(sweep: Sweep, variant: Variant, result: dict[str, Any], reused: bool = False) -> dict[str, Any]:
    """The record (sweep.csv row) of a variant from its run's summary or worker result."""
    metrics = result.get("metrics") or {}
    taken = {p.name for p in sweep.parameters} | set(RESERVED_NAMES)  # a metric never overwrites them
    wanted = sweep.metrics or [k for k, v in metrics.items() if isinstance(v, int | float) and k not in taken]
    row: dict[str, Any] = {"variant": variant.name, **variant.values, "status": result.get("status", "error"),
                           "wall_time_s": result.get("wall_time_s"), "steps": result.get("steps")}
    completed = row["status"] == "completed"
    for name in wanted:  # a run that did not complete has no results, only what its run directory kept
        row[name] = metrics.get(name) if completed else None
    row["acceptable"] = sweep.acceptable(metrics) if completed else (False if sweep.constraints else None)
    row["reused"] = reused
    row["message"] = result.get("message") or ""
    row["run_dir"] = f"variants/{variant.name}"
    return row


def _columns(sweep: Sweep, rows: list[dict[str, Any]]) -> list[str]:
    head = ["variant", *(p.name for p in sweep.parameters), "status", "wall_time_s", "steps"]
    tail = ["acceptable", "reused", "message", "run_dir"]
    metrics = list(sweep.metrics)
    for row in rows:
        metrics += [k for k in row if k not in head and k not in tail and k not in metrics]
    return head + metrics + tail


def _document(sweep: Sweep, rows: list[dict[str, Any]], status: str, wall_s: float, where: str) -> dict[str, Any]:
    counts: dict[str, int] = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    done = [row for row in rows if row["status"] == "completed"]
    missing = [m for m in dict.fromkeys([*sweep.metrics, *(c.metric for c in sweep.constraints)])
               if done and not any(row.get(m) is not None for row in done)]
    return {"sweep": sweep.name, "status": status, "sweep_file": str(sweep.path.resolve()),
            "case_file": str(sweep.case_path.resolve()), "lmesim_version": __version__, "where": where,
            "wall_time_s": round(wall_s, 3), "combine": sweep.combine, "variants_total": len(rows),
            "counts": counts, "acceptable": sum(1 for r in rows if r.get("acceptable") is True),
            "set": [f"{ov.path} = {toml_value(ov.value)}" for ov in sweep.common],
            "parameters": [{"name": p.name, "keys": list(p.keys), "mode": p.mode, "unit": p.unit,
                            "factor": p.factor, "values": list(p.shown)} for p in sweep.parameters],
            "metrics": sweep.metrics, "constraints": [c.text for c in sweep.constraints],
            "warnings": [f"metric {m!r}: no completed run reports it (its name misspelt?)" for m in missing],
            "records": rows}


def _earlier(root: Path, variant: Variant, digest: str) -> dict[str, Any] | None:
    """The summary of a variant that an earlier start completed with the same case, else None."""
    summary = read_summary(root / "variants" / variant.name)
    if (summary and summary.get("status") == "completed" and summary.get("case_hash") == digest
            and summary.get("lmesim_version") == __version__):  # another version may give other numbers
        return summary
    return None


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM stops the sweep as Ctrl-C does (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, _frame):
        raise KeyboardInterrupt(f"stopped by {signal.Signals(signum).name}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_sweep(path: str | Path, out: str | Path | None, scheduler: str | None = None, progress: bool = True,
              dry_run: bool = False, max_variants: int | None = None, overrides: list[str] | None = None
              ) -> SweepRecords:
    """Run a sweep file's variants (the API behind ``lmesim sweep``); see the module docstring.

    Parameters
    ----------
    path : the sweep file
    out : the sweep directory (new, empty, or an earlier start's); not needed for a dry run
    scheduler : address of a running Dask scheduler (``--scheduler``), instead of a LocalCluster
    dry_run : validate and list the variants (records with status ``planned``), write nothing
    max_variants : a limit replacing ``[sweep] max_variants``
    overrides : settings of the base case for every variant, after ``[sweep] set``: ``PATH=VALUE`` strings
        (``--set``) or ``{key path: value}``, as ``run_case`` takes them

    Raises
    ------
    InputError
        a bad sweep file, variant, ``out`` or scheduler: one line, nothing written.
    """
    root = check_sweep_dir(out) if not dry_run or out is not None else None
    extra = [f"{ov.path}={toml_value(ov.value)}" if not ov.label.startswith("--set ") else ov.label[6:]
             for ov in normalise_overrides(overrides)]
    sweep = load_sweep(path, max_variants, extra_set=extra)
    if dry_run:
        rows = [{"variant": v.name, **v.values, "status": "planned",
                 "overrides": "; ".join(f"{ov.path} = {toml_value(ov.value)}" for ov in v.overrides)}
                for v in sweep.variants]
        return SweepRecords(rows, "planned", None, sweep)
    assert root is not None
    digests = {v.name: case_hash(v.case) for v in sweep.variants}
    rows: dict[str, dict[str, Any]] = {}
    for v in sweep.variants:
        earlier = _earlier(root, v, digests[v.name]) if root.is_dir() else None
        rows[v.name] = (_record(sweep, v, earlier, reused=True) if earlier else
                        _record(sweep, v, {"status": "not_run", "message": "not run yet"}))
    todo = [v for v in sweep.variants if not rows[v.name]["reused"]]
    started = time.perf_counter()
    from lmesim.app.sweep_cluster import connect

    status, where = "completed", ""
    with _sigterm_as_interrupt():
        try:
            if not todo:
                where = "nothing to run: every variant completed earlier"
                _open(root, sweep)
                log.info("%s: %s", sweep.name, where)
            else:
                with connect(sweep.dask, sweep.cluster, scheduler, len(todo)) as workers:
                    where = workers.where
                    _open(root, sweep)
                    log.info("%s: %d variant%s to run (%d completed earlier) on %s", sweep.name, len(todo),
                             "s" * (len(todo) > 1), len(sweep.variants) - len(todo), where)
                    _write(root, sweep, rows, "running", started, where)
                    _submit_and_collect(sweep, todo, root, workers, rows, digests, progress,
                                        lambda: _write(root, sweep, rows, "running", started, where))
        except KeyboardInterrupt as exc:
            status = "interrupted"
            log.warning("%s: %s: the variants not finished are recorded as not_run", sweep.name,
                        str(exc) or "interrupted")
        if status == "interrupted" and root.is_dir():  # variants that finished while the workers were stopped
            for v in sweep.variants:
                earlier = _earlier(root, v, digests[v.name]) if rows[v.name]["status"] == "not_run" else None
                if earlier:
                    rows[v.name] = _record(sweep, v, earlier)
        records = list(rows.values())
        if root.is_dir():
            try:
                if status == "completed":
                    _write(root, sweep, rows, "drawing plots", started, where)
                    _plots(sweep, records, root)
            except KeyboardInterrupt as exc:  # the tables are whole; the next start draws the plots
                status = "interrupted"
                log.warning("%s: %s while drawing the plots", sweep.name, str(exc) or "interrupted")
            _write(root, sweep, rows, status, started, where)
    return SweepRecords(records, status, root, sweep)


def _open(root: Path, sweep: Sweep) -> None:
    """Create the sweep directory (OutputError naming it when that fails: a full disk, no permission)."""
    try:
        open_sweep_dir(root, sweep_text(sweep))
    except OSError as exc:
        raise OutputError(f"--out {root}: cannot write the sweep directory there ({exc.strerror or exc})") from None


def sweep_text(sweep: Sweep) -> str:
    """The sweep file as run: its text, with ``[sweep] case`` made absolute so that the copy runs from anywhere."""
    text = sweep.path.read_text()
    given = sweep.raw.get("sweep", {}).get("case")
    if isinstance(given, str) and given != str(sweep.case_path):
        pattern = re.compile(r"^(\s*case\s*=\s*)(\"[^\"]*\"|'[^']*')", re.M)
        text = pattern.sub(lambda m: m.group(1) + toml_value(str(sweep.case_path)), text, count=1)
    return text


def _write(root: Path, sweep: Sweep, rows: dict[str, dict[str, Any]], status: str, started: float,
           where: str) -> None:
    records = list(rows.values())
    write_tables(root, _document(sweep, records, status, time.perf_counter() - started, where), records,
                 _columns(sweep, records))


def _submit_and_collect(sweep: Sweep, todo: list[Variant], root: Path, workers: Any, rows: dict[str, dict[str, Any]],
                        digests: dict[str, str], progress: bool, written: Any) -> None:
    """Submit the variants as tasks and record each as it finishes (a progress bar over variants)."""
    import distributed

    client = workers.client
    futures = {}
    for v in todo:
        where = hashlib.sha256(str((root / "variants" / v.name).resolve()).encode()).hexdigest()[:8]
        key = f"lmesim-{sweep.name}-{v.name}-{digests[v.name][:12]}-{where}"  # two sweeps on one scheduler differ
        fut = client.submit(run_variant, str(sweep.case_path.resolve()), str((root / "variants" / v.name).resolve()),
                            v.overrides, workers.threads, digests[v.name], key=key, pure=False)
        futures[fut] = v
    bar = _bar(len(todo), sweep.name, progress)
    try:
        for fut in distributed.as_completed(list(futures)):
            v = futures.pop(fut)
            try:
                result = fut.result()
            except distributed.client.FutureCancelledError:
                result = {"status": "not_run", "message": "cancelled"}
            except Exception as exc:  # noqa: BLE001 - KilledWorker and friends: the variant is lost, not the sweep
                result = {"status": "lost", "message": f"{type(exc).__name__}: {exc} (a later start reruns it)"}
            fut.release()  # a finished variant's result is on the scheduler's side: a dead worker must not redo it
            del fut
            rows[v.name] = _record(sweep, v, result)
            if result.get("status") != "completed":
                log.warning("%s: variant %s %s: %s", sweep.name, v.name, result.get("status"),
                            result.get("message", ""))
            written()
            if bar is not None:
                done = [r["status"] for r in rows.values()]
                bad = len(done) - done.count("completed") - done.count("not_run")
                bar.set_postfix_str(f"{done.count('completed')} completed" + (f", {bad} not" if bad else ""),
                                    refresh=False)
                bar.update(1)
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise
    finally:
        if bar is not None:
            bar.close()


def _bar(total: int, name: str, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    try:
        return tqdm(total=total, desc=name, unit="variant", leave=False)
    except OSError:
        return None


def _plots(sweep: Sweep, records: list[dict[str, Any]], root: Path) -> None:
    """The sweep's plots; a plot that cannot be drawn is logged, never fatal."""
    try:
        from lmesim.io.sweep_plots import render_sweep_plots

        remove_plots(root / "plots")  # a plot this start does not draw must not look current

        render_sweep_plots([{"name": p.name, "unit": p.unit, "values": list(p.shown)} for p in sweep.parameters],
                           records, sweep.metrics,
                           [{"metric": c.metric, "op": c.op, "bound": c.bound, "text": c.text}
                            for c in sweep.constraints], sweep.combine, root / "plots")
    except (ImportError, ValueError, RuntimeError, OSError) as exc:
        log.warning("%s: the sweep plots could not be drawn: %s", sweep.name, exc)
