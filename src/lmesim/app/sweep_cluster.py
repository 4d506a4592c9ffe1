"""Where a sweep's variants run: a Dask LocalCluster, a running scheduler, or batch jobs.

* default: a ``dask.distributed.LocalCluster`` of worker *processes* on this machine, one
  variant at a time per worker, each run given ``threads_per_worker`` threads (numba,
  OpenMP and MKL are limited to that in the workers' environment), and as many workers as
  the cores allow (at most the variants to run);
* ``--scheduler ADDRESS`` or ``[dask] scheduler``: the workers of a running scheduler; they
  need lmesim installed and the sweep's folders on a shared file system;
* ``[cluster]``: batch jobs through ``dask-jobqueue`` (Slurm, PBS, SGE, LSF, HTCondor...).

An address that does not answer, or a missing package, is an input error naming it
(exit code 2), raised before the sweep writes anything.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from lmesim.core.errors import InputError

log = logging.getLogger(__name__)

#: environment variables that fix the threads of a run (numba, OpenMP as in libgomp, MKL PARDISO)
THREAD_VARIABLES = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def cores() -> int:
    """Cores this process may use (its CPU affinity, else the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def thread_environment(threads: int) -> dict[str, str]:
    """The environment that limits one run to ``threads`` threads."""
    return {name: str(threads) for name in THREAD_VARIABLES}


def local_workers(requested: int, threads: int, to_run: int) -> int:
    """LocalCluster workers: ``requested``, else the cores over the threads per run; at most ``to_run``."""
    n = requested if requested > 0 else max(1, cores() // threads)
    return max(1, min(n, max(to_run, 1)))


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise InputError("lmesim sweep runs on Dask: pip install 'lmesim[sweep]' (dask[distributed])") from None
    return distributed


@dataclass
class Workers:
    """A connected Dask client and a line saying where the variants run."""

    client: Any
    where: str
    threads: int


@contextmanager
def connect(dask: dict[str, Any], cluster: dict[str, Any] | None, scheduler: str | None,
            to_run: int) -> Iterator[Workers]:
    """A client on the sweep's workers (closed, with any cluster it started, on exit)."""
    distributed = _distributed()
    threads = int(dask["threads_per_worker"])
    timeout = float(dask["connect_timeout_s"])
    address = scheduler or dask["scheduler"]
    named = f"--scheduler {address}" if scheduler else f"[dask] scheduler = {address!r}"
    for noisy in ("distributed", "tornado", "asyncio"):  # their tracebacks of a cluster being stopped
        logging.getLogger(noisy).setLevel(logging.CRITICAL)
    if address:
        try:
            client = distributed.Client(address, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"{named}: no Dask scheduler answers there within {timeout:g} s "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'no answer'})"
                             ) from None
        try:
            try:
                client.wait_for_workers(1, timeout=timeout)
            except (TimeoutError, OSError):
                raise InputError(f"{named}: the scheduler has no worker after {timeout:g} s (start workers with "
                                 f"dask worker {address})") from None
            n = len(client.scheduler_info().get("workers", {}))
            yield Workers(client, f"the scheduler at {address} ({n} workers now)", threads)
        finally:
            client.close()
        return
    if cluster is not None:  # threads_per_worker is 1 (load_sweep): dask-jobqueue gives a worker cores/processes
        with _jobqueue(cluster, threads) as (client, where):
            yield Workers(client, where, threads)
        return
    n = local_workers(int(dask["workers"]), threads, to_run)
    with _workers_ignore_sigint():
        # ":0": its HTTP server on a free port (with None it still takes 8787, and warns when another sweep has it)
        local = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                         silence_logs=logging.ERROR, env=thread_environment(threads))
    try:
        client = distributed.Client(local, timeout=timeout)
        try:
            yield Workers(client, f"a local Dask cluster of {n} worker{'s' * (n > 1)} x {threads} "
                          f"thread{'s' * (threads > 1)}", threads)
        finally:
            client.close()
    finally:
        local.close()


@contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """Start worker processes with SIGINT ignored (a Python started so keeps ignoring it).

    A Ctrl-C at a terminal reaches the whole process group: without this every worker printed
    a KeyboardInterrupt traceback; the sweep (this process) stops them itself.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def _jobqueue(cluster: dict[str, Any], threads: int) -> Iterator[tuple[Any, str]]:
    """A dask-jobqueue cluster of ``cluster["jobs"]`` batch jobs, and its client."""
    from lmesim.app.sweep_spec import CLUSTER_KINDS

    try:
        import dask_jobqueue
    except ImportError:
        raise InputError("[cluster] needs dask-jobqueue: pip install 'lmesim[cluster]'") from None
    distributed = _distributed()
    processes = cluster["processes"] or cluster["cores"]
    kwargs: dict[str, Any] = {"cores": cluster["cores"], "memory": cluster["memory"], "processes": processes,
                              "job_extra_directives": list(cluster["job_directives"]),
                              "job_script_prologue": [*(f"export {k}={v}" for k, v in
                                                        thread_environment(threads).items()),
                                                      *cluster["prologue"]]}
    for key in ("walltime", "queue", "account"):
        if cluster[key]:
            kwargs[key] = cluster[key]
    cls = getattr(dask_jobqueue, CLUSTER_KINDS[cluster["kind"]])
    try:
        jobs = cls(**kwargs)
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(f"[cluster] kind = {cluster['kind']!r}: the cluster cannot be set up ({exc})") from None
    try:
        jobs.scale(jobs=cluster["jobs"])
        client = distributed.Client(jobs)
        try:
            yield client, (f"{cluster['jobs']} {cluster['kind']} jobs of {processes} workers "
                           f"({cluster['cores']} cores, {cluster['memory']})")
        finally:
            client.close()
    finally:
        jobs.close()
