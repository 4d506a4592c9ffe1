"""Splicing one section of the validation report (docs/validation.md) without rerunning the rest."""

from __future__ import annotations

import functools
import logging
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

log = logging.getLogger(__name__)


def splice_section(report: Path, heading: str, section: str, until: str = "\n## ") -> None:
    """Replace the text from ``heading`` up to the next ``until`` heading that is not part of the
    section by ``section`` (append it when the heading is missing).

    A section may span several ``## `` headings (the coupled solver's): the end is the first
    ``until`` after the start whose heading does not occur in ``section`` itself.
    """
    text = report.read_text() if report.exists() else ""
    if heading not in text:
        report.write_text(text.rstrip("\n") + "\n\n" + section)
        return
    start = text.index(heading)
    nxt = text.find(until, start + len(heading))
    while nxt >= 0:
        line = text[nxt + 1:text.find("\n", nxt + 1)]
        if line not in section:
            break
        nxt = text.find(until, nxt + 1)
    report.write_text(text[:start] + section + (text[nxt + 1:] if nxt >= 0 else ""))


def report_arguments(description: str, argv: list[str] | None) -> tuple[Path, Path, Path]:
    """(out, report, figures) of a validation script's command line (``--out``, ``--report``), with
    INFO logging set and the figures folder beside the report made."""
    import argparse
    import logging

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", default="runs/validate")
    parser.add_argument("--report", default="docs/validation.md")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    report = Path(args.report)
    figdir = report.parent / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    return Path(args.out), report, figdir


def splice_script(description: str, heading: str, section: Callable[[Path], str], argv: list[str] | None) -> int:
    """The ``main`` of a script that rewrites one section of the report: ``section(out)`` (markdown,
    from the runs under ``--out``) replaces the one at ``heading`` in ``--report``; exit code 0."""
    out, report, _ = report_arguments(description, argv)
    splice_section(report, heading, section(out))
    log.info("wrote %s", report)
    return 0


def run_for_report(path: str | Path, out: str | Path, *args: Any, **kwargs: Any) -> dict[str, Any]:
    """:func:`lmesim.app.runner.run_case` for a validation script: a run stopped by a signal (Ctrl-C,
    SIGTERM: its summary says ``interrupted``) stops the script with exit code 130, where the script
    would otherwise go on to its next run and write a report of partial runs."""
    from lmesim.app.runner import run_case

    summary = run_case(path, out, *args, **kwargs)
    stop_if_interrupted(summary.get("status", ""), str(out))
    return summary


def stop_if_interrupted(status: str, what: str) -> None:
    """The same for a sweep of a validation script (its records' ``status``)."""
    if status == "interrupted":
        log.error("%s: interrupted; the validation stops, the report is not written", what)
        raise SystemExit(130)


def run_script(main: Callable[[], int]) -> NoReturn:
    """Run a validation script's ``main`` as a command: SIGTERM is taken as Ctrl-C, and either stops the
    script with exit code 130 and one line, also between runs (a run it interrupts stops itself, and
    :func:`run_for_report` exits 130)."""

    def terminate(_signum, _frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    try:
        code = main()
    except KeyboardInterrupt:
        log.error("interrupted; the validation stops, the report is not written")
        code = 130
    raise SystemExit(code)


@functools.cache
def source_digest() -> str:
    """A digest (hex) of the lmesim package's Python sources: a validation script reads a run back only
    while both its case and the code that computed it are unchanged (computed once a process)."""
    import hashlib

    import lmesim

    root = Path(lmesim.__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()
