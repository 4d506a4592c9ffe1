"""Plots drawn by a child process that imports matplotlib while the run computes.

A short command-line run spends about half a second importing matplotlib and as much
again drawing its PNGs, after the last step. :class:`PlotWorker` starts
``python -m lmesim.io.plot_worker`` when the run starts: the child imports matplotlib
on another core while the parent reads the case, builds the basis and steps. At the
end the parent hands it the :class:`~lmesim.core.outputs.PlotRequest` list (pickled on
its stdin); the child draws them, several at once on Linux (one forked process per
core, forked after the import), and answers one JSON line per plot on its stdout. The
parent waits for the answers before it writes ``summary.json``, so a run directory
still holds every plot when it says it is complete.

The child runs in its own session: Ctrl-C at the terminal stops the parent's steps
(which then asks for its plots) but never the child. A child that cannot start, dies
or answers nothing leaves the plots to the caller (:meth:`PlotWorker.render` returns
None), which draws them itself. A parent that dies closes the child's stdin, and the
child exits. Worth it only where matplotlib is not imported yet: the runner starts a
worker for ``lmesim run`` (one case per process), not for API calls in a session.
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
            [sys.executable, "-m", "lmesim.io.plot_worker"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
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
        proc, self._proc = self._proc, None
        if proc is None:
            return None
        try:
            out, err = proc.communicate(pickle.dumps(jobs, protocol=pickle.HIGHEST_PROTOCOL))
        except BaseException:  # a second Ctrl-C while waiting: no orphan left drawing
            proc.kill()
            proc.wait()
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
        """Stop an unused child (it exits at the end of its stdin)."""
        proc, self._proc = self._proc, None
        if proc is not None:
            try:
                proc.stdin.close()
                proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                proc.kill()
                proc.wait()
            for stream in (proc.stdout, proc.stderr):
                stream.close()

    def __del__(self) -> None:
        if getattr(self, "_proc", None) is not None:
            self._proc.kill()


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
    import lmesim.io.plots  # noqa: F401  (the import this process exists to do early)

    data = sys.stdin.buffer.read()
    if not data:  # the parent closed the worker unused
        return
    for answer in draw_all(pickle.loads(data)):
        sys.stdout.write(json.dumps(answer) + "\n")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
