"""Command line: ``lmesim run``, ``lmesim check``, ``lmesim cases``.

Exit codes: 0 success; 1 the solver failed (results so far are kept, the
summary says where and when); 2 bad input (one line on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import logging
import sys

from lmesim import __version__

log = logging.getLogger("lmesim")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lmesim", description="Meshfree LME thermo-mechanics (SI units).")
    p.add_argument("--version", action="version", version=f"lmesim {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a case file (or a shipped example by name)")
    run.add_argument("case", help="CASE.toml or the name of a shipped example")
    run.add_argument("--out", required=True, help="run directory to write")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    chk = sub.add_parser("check", help="validate a case file without running it")
    chk.add_argument("case")
    sub.add_parser("cases", help="list the shipped examples")
    sub.add_parser("materials", help="list the shipped material presets (docs/materials.md)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    from lmesim.app.examples import resolve, shipped_cases
    from lmesim.app.runner import INPUT_ERRORS, check_case, run_case

    if args.command == "materials":
        from lmesim.materials.presets import PRESETS

        for name, factory in PRESETS.items():
            mat = factory()
            laws = " + ".join(d.model for d in mat.flow.domains)
            sys.stdout.write(f"{name:24s} {laws:28s} {mat.source}\n")
        return 0
    if args.command == "cases":
        for name, _path, desc in shipped_cases():
            sys.stdout.write(f"{name:28s} {desc}\n")
        return 0
    try:
        path = resolve(args.case)
        if args.command == "check":
            case = check_case(path)
            if case.analysis == "material_point":
                detail = f"{case['loading']['path']}, {max(1, len(case.variants))} run(s)"
            else:
                detail = f"{len(case.bcs)} boundary conditions, {len(case.probes)} probes"
            sys.stdout.write(f"{path}: ok ({case.analysis}, {detail})\n")
            return 0
        summary = run_case(path, args.out, progress=not args.no_progress)
    except INPUT_ERRORS as exc:
        sys.stderr.write(f"lmesim: error: {exc}\n")
        return 2
    if summary["status"] != "completed":
        sys.stderr.write(f"lmesim: {summary['case']} failed: {summary.get('message', '')}\n")
        return 1
    metrics = ", ".join(f"{k} = {v:.6g}" for k, v in summary.get("metrics", {}).items())
    sys.stdout.write(f"{summary['case']}: completed in {summary['wall_time_s']:.2f} s, "
                     f"{summary['steps']} steps -> {args.out}\n  {metrics}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
