"""Command line: ``lmesim run``, ``lmesim check``, ``lmesim sweep``, ``lmesim cases``, ``lmesim materials``.

Exit codes: 0 success; 1 the solver failed (results so far are kept, ``summary.json``
says ``failed`` and where and when); 2 bad input (one line on stderr, nothing written);
130 interrupted by Ctrl-C or SIGTERM (results so far are kept, ``summary.json`` says
``interrupted``; before the steps, while the case is read and prepared, the process exits
at once with one line and writes nothing). ``lmesim run CASE --out DIR --restart`` continues the run in DIR from
its newest checkpoint (docs/outputs.md); a restart that cannot be done is bad input (2).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading

from lmesim import __version__

log = logging.getLogger("lmesim")

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line on stderr (exit code 2), like every other bad input."""

    def error(self, message: str):
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="lmesim", description="Meshfree LME thermo-mechanics (SI units).")
    p.add_argument("--version", action="version", version=f"lmesim {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging of lmesim (not of its libraries)")
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a case file (or a shipped example by name)")
    run.add_argument("case", help="CASE.toml or the name of a shipped example")
    run.add_argument("--out", required=True, help="run directory to write (new, empty, or an earlier run's)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--restart", action="store_true",
                     help="continue the run in --out from its newest checkpoint (same case, same lmesim version)")
    chk = sub.add_parser("check", help="validate a case file without running it")
    chk.add_argument("case")
    for cmd in (run, chk):
        cmd.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", dest="overrides",
                         help="set a key of the case before it is validated, e.g. --set material.young_Pa=2.1e11, "
                              "--set 'bc[ram].force_N.values=[0, -2e4]' (repeatable; docs/cases.md, Overrides)")
    for cmd in (run, chk):  # also after the command (lmesim check -v CASE); SUPPRESS keeps a -v given before it
        cmd.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                         help="debug logging; check: what each [[bc]] acts on (nodes, boundary area)")
    swp = sub.add_parser("sweep", help="run the variants of a sweep file on Dask (docs/sweeps.md)")
    swp.add_argument("sweep", help="SWEEP.toml or the name of a shipped sweep (lmesim cases)")
    swp.add_argument("--out", help="sweep directory to write (new, empty, or an earlier start's: its completed "
                     "variants are kept)")
    swp.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    swp.add_argument("--dry-run", action="store_true", help="validate and list the variants, write nothing")
    swp.add_argument("--max-variants", type=int, help="largest number of variants (replaces [sweep] max_variants)")
    swp.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", dest="overrides",
                     help="set a key of the base case for every variant (after [sweep] set; repeatable)")
    swp.add_argument("--no-progress", action="store_true", help="no progress bar")
    swp.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS, help="debug logging")
    sub.add_parser("cases", help="list the shipped examples")
    sub.add_parser("materials", help="list the shipped material presets (docs/materials.md)")
    return p


def _logging(verbose: bool) -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger("lmesim")
    root.handlers[:] = [handler]
    root.setLevel(logging.DEBUG if verbose else logging.INFO)
    root.propagate = False
    for noisy in ("numba", "matplotlib", "PIL"):
        logging.getLogger(noisy).setLevel(logging.WARNING)


_RUN_DONE = False  # set once run_case has returned: a signal then comes after the summary


def _set_run_done() -> None:
    global _RUN_DONE
    _RUN_DONE = True


def _exit_at_once(signum, _frame):
    """SIGINT/SIGTERM outside the steps (reading and preparing the case): exit 130 now, raising nothing.

    Raising KeyboardInterrupt from the handler, as this did, raised it wherever Python
    was: while numba loads its kernels that is inside its ctypes callbacks, which swallow
    the exception or hand it back to C. Sending SIGTERM 1.4-3.2 s after ``lmesim run
    examples/taylor_bar.toml`` started gave, in 50 tries, 47 clean stops, one segfault
    (exit -11), one SystemError traceback (exit 1) and one run that ignored the signal and
    completed (exit 0). Nothing of the run directory exists yet (the runner's own handler
    takes over before it is opened, and stops between steps), so leaving at once loses
    nothing; the plot child dies with this process.
    """
    name = signal.Signals(signum).name
    where = ("after the run (its directory is complete)" if _RUN_DONE else
             "before the steps: no run directory was written")
    try:
        os.write(2, f"lmesim: interrupted by {name} {where}\n".encode())
    except OSError:
        pass
    os._exit(EXIT_INTERRUPTED)


def main(argv: list[str] | None = None) -> int:
    global _RUN_DONE
    args = _parser().parse_args(argv)
    _logging(args.verbose)
    _RUN_DONE = False
    # SIGINT and SIGTERM stop at once (exit code 130) while the case is read and prepared;
    # during the steps the runner turns both into a clean stop that keeps the results
    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {s: signal.signal(s, _exit_at_once) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _main(args)
    except KeyboardInterrupt:
        _write_err("lmesim: interrupted\n")
        return EXIT_INTERRUPTED
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _main(args: argparse.Namespace) -> int:
    from lmesim.app.examples import resolve, shipped_cases
    from lmesim.app.runner import INPUT_ERRORS, check_analysis, describe, run_case

    if args.command == "materials":
        from lmesim.materials.presets import PRESETS

        for name, factory in PRESETS.items():
            mat = factory()
            laws = " + ".join(d.model for d in mat.flow.domains)
            _write_out(f"{name:24s} {laws:28s} {mat.source}\n")
        return EXIT_OK
    if args.command == "cases":
        for name, _path, desc in shipped_cases():
            _write_out(f"{name:28s} {desc}\n")
        from lmesim.app.examples import shipped_sweeps

        sweeps = shipped_sweeps()
        if sweeps:
            _write_out("\nsweeps (lmesim sweep NAME --out DIR):\n")
            for name, _path, desc in sweeps:
                _write_out(f"{name:28s} {desc}\n")
        return EXIT_OK
    if args.command == "sweep":
        return _sweep(args)
    try:
        path = resolve(args.case)  # a str: a name may mean a shipped example
        if args.command == "check":
            analysis = check_analysis(path, args.overrides or None)
            _write_out(f"{path}: ok ({describe(analysis.case)})\n")
            if args.verbose:  # what each [[bc]] acts on: a box that misses part of a face shows here
                for line in analysis.condition_report():
                    _write_out(f"  {line}\n")
            return EXIT_OK
        log.debug("running %s into %s", path, args.out)
        summary = run_case(path, args.out, args.overrides or None, progress=not args.no_progress, restart=args.restart,
                           plot_process=True)
        _set_run_done()
    except INPUT_ERRORS as exc:
        _write_err(f"lmesim: error: {exc}\n")
        return EXIT_INPUT
    except OSError as exc:  # the run directory could not be finished (disk full, removed)
        _write_err(f"lmesim: error: writing {args.out if args.command == 'run' else args.case}: {exc}\n")
        return EXIT_FAILED
    if summary["status"] == "interrupted":
        _write_err(f"lmesim: {summary['case']} interrupted: {summary.get('message', '')}\n")
        return EXIT_INTERRUPTED
    if summary["status"] != "completed":
        _write_err(f"lmesim: {summary['case']} failed: {summary.get('message', '')}\n")
        return EXIT_FAILED
    metrics = ", ".join(f"{k} = {v:.6g}" for k, v in summary.get("metrics", {}).items() if v is not None)
    _write_out(f"{summary['case']}: completed in {summary['wall_time_s']:.2f} s, "
               f"{summary['steps']} steps -> {args.out}\n  {metrics}\n")
    return EXIT_OK


def _sweep(args: argparse.Namespace) -> int:
    """``lmesim sweep``: exit 0 when every variant completed, 1 when some did not, 130 when interrupted."""
    from lmesim.app.runner import INPUT_ERRORS
    from lmesim.app.sweep import run_sweep
    from lmesim.io.keypaths import format_value

    if args.out is None and not args.dry_run:
        _write_err("lmesim: error: lmesim sweep needs --out DIR (or --dry-run)\n")
        return EXIT_INPUT
    if args.max_variants is not None and args.max_variants < 1:
        _write_err(f"lmesim: error: --max-variants {args.max_variants} must be >= 1\n")
        return EXIT_INPUT
    # the sweep's own handler takes SIGINT and SIGTERM from here: it cancels the variants and writes the tables
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        records = run_sweep(args.sweep, args.out, scheduler=args.scheduler, progress=not args.no_progress,
                            dry_run=args.dry_run, max_variants=args.max_variants, overrides=args.overrides)
    except INPUT_ERRORS as exc:
        _write_err(f"lmesim: error: {exc}\n")
        return EXIT_INPUT
    if args.dry_run:
        sweep = records.sweep
        _write_out(f"{sweep.name}: {len(records)} variants of {sweep.case_path.resolve()} ({sweep.combine})\n")
        for row in records:
            values = "  ".join(f"{p.name} = {format_value(row[p.name])}" for p in sweep.parameters)
            _write_out(f"  {row['variant']}  {values}\n")
            if getattr(args, "verbose", False):
                _write_out(f"        {row['overrides']}\n")
        return EXIT_OK
    statuses = [r["status"] for r in records]
    done = statuses.count("completed")
    accepted = sum(1 for r in records if r.get("acceptable") is True)
    written = f" -> {args.out}" if records.out is not None and records.out.is_dir() else "; nothing written"
    line = (f"{records.sweep.name}: {done} of {len(records)} variants completed"
            + (f", {accepted} acceptable" if records.sweep.constraints else "") + f"{written}\n")
    if records.status == "interrupted":
        _write_err(f"lmesim: sweep interrupted: {line}")
        return EXIT_INTERRUPTED
    _write_out(line)
    return EXIT_OK if done == len(records) else EXIT_FAILED


def _write_out(text: str, stream: str = "stdout") -> None:
    """Write to a standard stream that may be closed (`| head`, `>&-`): the text is lost, not the run."""
    out = getattr(sys, stream)
    if out is None:
        return
    try:
        out.write(text)
        out.flush()
    except (BrokenPipeError, ValueError):
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, out.fileno())  # so that the interpreter's own flush at exit stays quiet
            os.close(devnull)
        except (OSError, ValueError):
            pass


def _write_err(text: str) -> None:
    _write_out(text, "stderr")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
