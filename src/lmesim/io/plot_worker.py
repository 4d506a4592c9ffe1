"""Plots drawn by a child process that imports matplotlib while the run computes.

A short command-line run spends about half a second importing matplotlib and as much
again drawing its PNGs, after the last step. :class:`PlotWorker` starts
``python -m lmesim.io.plot_worker`` when the run starts: the child imports matplotlib
on another core while the parent reads the case, builds the basis and steps. At the
end the parent hands it the :class:`~lmesim.core.outputs.PlotRequest` list (pickled on
its stdin); the child draws them, several at once on Linux (one forked process per
core, forked after the import), and answers one JSON line per plot on its stdout. The
parent waits for the answers before it writes ``summary.json``, so a finished run
directory holds every plot that could be drawn (the others are named in its warnings).

The child runs in its own session: Ctrl-C at the terminal stops the parent's steps
(which then asks for its plots) but never the child. A child that cannot start, dies
or answers nothing leaves the plots to the caller (:meth:`PlotWorker.render` returns
None), which draws them itself; a plot that fails in the child is reported, and the
runner names it in ``summary.json``'s warnings. The child never outlives its parent: it
exits at the end of its stdin, which closes when the parent dies, and on Linux the
kernel kills it (and its drawing processes) when the parent dies while it draws
(``PR_SET_PDEATHSIG``); a parent that stops waiting kills the child's whole process
group. Each PNG is drawn into ``NAME.partial`` and renamed when whole. The child starts
with ``python -P``: the working directory is not on its path. Worth it only where
matplotlib is not imported yet: the runner starts a worker for ``lmesim run`` (one case
per process) on two cores or more, not for API calls in a session.
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

from lmesim.core.outputs import PlotRequest

log = logging.getLogger(__name__)

#: A plot job: the request and the folder to draw it into.
Job = tuple[PlotRequest, str]


class PlotWorker:
    """A started plot child (see the module docstring); :meth:`close` it if it is not used."""

    def __init__(self) -> None:
        package_root = str(Path(__file__).resolve().parents[2])  # the child imports this lmesim
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (package_root, env.get("PYTHONPATH", "")) if p)
        self._proc: subprocess.Popen | None = subprocess.Popen(
            [sys.executable, "-P", "-m", "lmesim.io.plot_worker", str(os.getpid())],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, env=env, start_new_session=True)

    @classmethod
    def start(cls) -> PlotWorker | None:
        """A worker, or None on one core or where no child process can be started (then the caller draws).

        On one core the child's import competes with the run instead of overlapping it:
        measured 1.43 s against 1.27 s for the conduction plate drawing in process.
        """
        if _cores() < 2:
            return None
        try:
            return cls()
        except OSError as exc:
            log.debug("plot worker not started: %s", exc)
            return None

    def render(self, jobs: list[Job]) -> list[tuple[str, str | None]] | None:
        """Draw ``jobs`` in the child; [(filename, error or None)] per job, or None if the child failed.

        Blocks until the child has answered for every job (or died). The worker is
        closed afterwards.
        """
        if self._proc is None:
            return None
        try:
            data = pickle.dumps(jobs, protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            log.debug("plot worker not used: the plots cannot be sent (%s)", exc)
            self.close()
            return None
        proc, self._proc = self._proc, None
        try:
            out, err = proc.communicate(data)
        except BaseException:  # a second Ctrl-C while waiting: no drawing process left behind
            _kill_group(proc)
            raise
        answers: dict[str, str | None] = {}
        for line in out.decode(errors="replace").splitlines():
            try:
                answer = json.loads(line)
                answers[answer["file"]] = answer["error"]
            except (ValueError, KeyError, TypeError):
                continue
        if proc.returncode != 0 or len(answers) != len(jobs):
            log.debug("plot worker failed (exit code %s): %s", proc.returncode,
                      err.decode(errors="replace").strip().splitlines()[-1:] or "no message")
            return None
        return [(request.filename, answers.get(request.filename, "no answer")) for request, _ in jobs]

    def close(self) -> None:
        """Stop an unused child at once (it has nothing to finish)."""
        proc, self._proc = self._proc, None
        if proc is not None:
            _kill_group(proc)

    def __del__(self) -> None:
        if getattr(self, "_proc", None) is not None:
            _kill_group(self._proc)


def _kill_group(proc: subprocess.Popen) -> None:
    """Kill the child and the drawing processes it forked (its session's group), reap it, close its pipes."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # start_new_session: the group id is the child's pid
    except (ProcessLookupError, PermissionError, AttributeError):
        proc.kill()
    proc.wait()
    for stream in (proc.stdin, proc.stdout, proc.stderr):
        try:
            stream.close()
        except (OSError, ValueError):
            pass


def _die_with_parent() -> None:
    """On Linux, ask the kernel to kill this process when its parent dies (a no-op elsewhere)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _draw(job: Job) -> dict[str, str | None]:
    from lmesim.io.plots import render

    request, folder = job
    try:
        render(request, Path(folder))
        return {"file": request.filename, "error": None}
    except Exception as exc:  # reported to the parent, which logs it: one bad plot loses no other
        return {"file": request.filename, "error": f"{type(exc).__name__}: {exc}"}


def _cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def draw_all(jobs: list[Job]) -> list[dict[str, str | None]]:
    """Draw the jobs, on several cores by forked processes on Linux; one answer per job, in order."""
    groups = min(len(jobs), _cores()) if sys.platform.startswith("linux") else 1
    if groups <= 1:
        return [_draw(job) for job in jobs]
    children = []
    for g in range(1, groups):
        read_end, write_end = os.pipe()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - runs in the forked child
            _die_with_parent()
            os.close(read_end)
            try:
                answers = [(i, _draw(job)) for i, job in enumerate(jobs) if i % groups == g]
                os.write(write_end, json.dumps(answers).encode())
            finally:
                os._exit(0)
        os.close(write_end)
        children.append((pid, read_end))
    answers = dict((i, _draw(job)) for i, job in enumerate(jobs) if i % groups == 0)
    for pid, read_end in children:
        with os.fdopen(read_end, "rb") as f:
            data = f.read()
        os.waitpid(pid, 0)
        try:
            answers.update((int(i), a) for i, a in json.loads(data or b"[]"))
        except ValueError:
            pass
    return [answers.get(i, {"file": job[0].filename, "error": "its drawing process died"})
            for i, job in enumerate(jobs)]


def main() -> None:
    """The child: import matplotlib, read the pickled jobs from stdin, draw, answer on stdout."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when the run stops
    _die_with_parent()
    if len(sys.argv) > 1 and os.getppid() != int(sys.argv[1]):  # the parent died before that took effect
        return
    import lmesim.io.plots  # noqa: F401  (the import this process exists to do early)

    data = sys.stdin.buffer.read()
    if not data:  # the parent closed the worker unused
        return
    for answer in draw_all(pickle.loads(data)):
        sys.stdout.write(json.dumps(answer) + "\n")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
