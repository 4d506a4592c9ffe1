"""Write ``docs/case-keys.md``: every case-file key of every analysis, from the declarations.

The table is generated from what the analyses declare (``Analysis.sections``,
``material_keys``, ``bc_types``, ``arrays``) and the loader's own sections, so it cannot
drift from the code; ``tests/app/test_keydocs.py`` fails when the committed file is stale.
Run ``python -m lmesim.app.keydocs docs/case-keys.md`` to regenerate it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from lmesim.analyses.base import analyses
from lmesim.analyses.material_keys import MATERIAL
from lmesim.core.schema import REQUIRED, Key
from lmesim.io.case import CASE, OUTPUT


def _default(key: Key) -> str:
    if key.default is REQUIRED:
        return "required"
    if key.default is None:
        return "-"
    if isinstance(key.default, bool):
        return "true" if key.default else "false"
    if isinstance(key.default, str):
        return f'"{key.default}"'
    return f"{key.default:g}" if isinstance(key.default, float) else str(key.default)


def _table(spec: dict[str, Key]) -> list[str]:
    lines = ["| key | default | meaning |", "|---|---|---|"]
    for name, key in spec.items():
        lines.append(f"| `{name}` | {_default(key)} | {key.doc.replace('|', '/')} |")
    return lines


def render() -> str:
    """The whole reference as Markdown."""
    out = ["# Case-file keys (generated)", "",
           "Generated from the analyses' declarations by `python -m lmesim.app.keydocs docs/case-keys.md`;",
           "do not edit by hand. `docs/cases.md` explains how the pieces fit. SI units: the unit is part",
           "of each key's name. A key or section that an analysis does not read is refused.", "",
           "## Every analysis", "", "### [case]", "", *_table(CASE), "", "### [output]", "", *_table(OUTPUT), ""]
    for name, cls in analyses().items():
        out += [f"## `{name}`: {cls.description}", ""]
        sections = ", ".join(f"`[{s}]`" + (" (required)" if s in cls.required_sections else "")
                             for s in cls.sections)
        out += [f"Sections: {sections or 'none beyond [case], [output], [material]'}.", ""]
        keys = [k for k in cls.material_keys]
        out += ["### [material]", "", *_table({k: MATERIAL[k] for k in keys}), ""]
        for section, spec in cls.sections.items():
            out += [f"### [{section}]", "", *_table(spec), ""]
        for array, spec in cls.arrays.items():
            out += [f"### [[{array}]]", "", *_table(spec), ""]
        for bc_type, spec in cls.bc_types.items():
            out += [f"### [[bc]] type = \"{bc_type}\"", "", *_table(spec), ""]
    from lmesim.app.sweep_spec import CLUSTER, DASK, PARAMETER, SWEEP

    out += ["## Sweep files (`lmesim sweep`, docs/sweeps.md)", "",
            "A sweep file has its own sections; the case keys it varies are the ones above, addressed by key",
            "paths (docs/cases.md, Overrides).", "", "### [sweep]", "", *_table(SWEEP), "",
            "### [[parameter]]", "", *_table(PARAMETER), "", "### [dask]", "", *_table(DASK), "",
            "### [cluster]", "", *_table(CLUSTER), ""]
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    text = render()
    if args:
        Path(args[0]).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
