"""Sweep files: many runs of one case, the values to vary given by the case's own key paths.

A sweep file (TOML, docs/sweeps.md, every key in docs/case-keys.md) names a base case, the
parameters to vary (each one or more key paths of the case, as ``--set`` takes them, with a
list of values, an evenly spaced range or scale factors on the base case's value), whether
they combine as a full grid or as given combinations, the metrics to collect and the
constraints that make a run acceptable. :func:`load_sweep` validates it and expands it into
variants; every variant's case is validated here, before anything runs or is written, so a
bad value in one variant stops the sweep with a one-line error naming the parameter.
"""

from __future__ import annotations

import copy
import itertools
import math
import operator
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lmesim.app.examples import resolve, resolve_sweep
from lmesim.core.case import Case
from lmesim.core.errors import CaseError, InputError
from lmesim.core.schema import REQUIRED, Key, label, one_of, positive, validate_table
from lmesim.io.case import load_case, read_toml
from lmesim.io.keypaths import (
    Override,
    OverrideError,
    apply_overrides,
    concrete_steps,
    format_value,
    get_value,
    parse_assignment,
    parse_path,
)

__all__ = ["CLUSTER", "DASK", "PARAMETER", "SWEEP", "Constraint", "Parameter", "Sweep", "Variant", "load_sweep"]

#: the default largest number of variants a sweep may expand to
MAX_VARIANTS = 1000


def _column_name(v: Any) -> str | None:
    """A parameter's name: a label (printable, no commas, colons or quotes) that names a sweep.csv column."""
    problem = label(v)
    return problem.replace("history.csv columns", "a sweep.csv column") if problem else None


def _non_empty_list(v: Any) -> str | None:
    if isinstance(v, list) and not v:
        return "must not be empty"
    return None


def _numbers(v: Any) -> str | None:
    if not isinstance(v, list):
        return None
    if not v:
        return "must not be empty"
    if any(isinstance(x, bool) or not isinstance(x, int | float) for x in v):
        return "must be a list of numbers"
    return None


def _range_problem(v: Any) -> str | None:
    if not isinstance(v, dict):
        return None
    if set(v) != {"start", "stop", "count"}:
        return "must be a table {start, stop, count} (evenly spaced, both ends included)"
    if any(isinstance(v[k], bool) or not isinstance(v[k], int | float) for k in ("start", "stop")):
        return "must have numbers start and stop"
    if isinstance(v["count"], bool) or not isinstance(v["count"], int) or v["count"] < 1:
        return "must have an integer count >= 1"
    return None


def _strings(v: Any) -> str | None:
    if isinstance(v, list) and any(not isinstance(x, str) or not x.strip() for x in v):
        return "must be a list of non-empty strings"
    return None


SWEEP = {
    "name": Key(str, REQUIRED, "sweep name, used in outputs (printable, no commas or colons)", label),
    "case": Key(str, REQUIRED, "the base case: a case file (relative to the sweep file) or a shipped example's "
                "name (lmesim cases)"),
    "description": Key(str, "", "free text"),
    "combine": Key(str, "grid", "grid: every combination of the parameters' values; list: the i-th values of "
                   "every parameter together (all parameters need as many values)", one_of("grid", "list")),
    "set": Key(list, [], "overrides of the base case for every variant, as --set takes them: [\"PATH=VALUE\", ...] "
               "(e.g. \"geometry.divisions=[4, 16]\")", _strings),
    "metrics": Key(list, [], "summary.json metrics collected in sweep.csv and plotted (empty: every metric the "
                   "runs report)", _strings),
    "constraints": Key(list, [], "conditions on metrics that make a run acceptable: \"METRIC < NUMBER\" (<, <=, >, "
                       ">=), e.g. \"peak_temperature_K < 1733\"; every one must hold", _strings),
    "max_variants": Key(int, MAX_VARIANTS, f"largest number of variants the sweep may expand to (default "
                        f"{MAX_VARIANTS}): a guard against a grid larger than meant", positive),
}

PARAMETER = {
    "name": Key(str, REQUIRED, "the parameter's name: its sweep.csv column and plot label (printable, no commas, "
                "colons or quotes)", _column_name),
    "key": Key(str, None, "key path of the case the value is set at, as --set takes it (e.g. material.young_Pa, "
               "initial.velocity_m_s[1], bc[ram].force_N.values[1]); give key or keys"),
    "keys": Key(list, None, "several key paths set to the same value (e.g. both entries of a loading table's "
                "plateau)", _strings),
    "values": Key(list, None, "the values, as they go into the case (times factor, if given)", _non_empty_list),
    "range": Key(dict, None, "evenly spaced values {start, stop, count}, both ends included", _range_problem),
    "scale": Key(list, None, "factors on the base case's value at each key (a number, every number of a list, "
                 "or a {times_s, values} table's values): the parameter's value is the factor", _numbers),
    "factor": Key(float, 1.0, "what one unit of the parameter's values is in the case's unit, e.g. -7.069e2 N per MPa "
                  "for a pressure in MPa set as a platen force in N (values and range only)"),
    "unit": Key(str, "", "unit of the parameter's values, for plot labels (e.g. rpm, MPa)"),
}

DASK = {
    "scheduler": Key(str, "", "address of a running Dask scheduler (tcp://host:8786); empty: a LocalCluster on "
                     "this machine (--scheduler wins)"),
    "workers": Key(int, 0, "LocalCluster workers (0: the cores over threads_per_worker, at most the variants to "
                   "run)", lambda v: None if v >= 0 else "must be >= 0"),
    "threads_per_worker": Key(int, 1, "threads of each worker's run (numba, MKL and OpenMP threads are set to it, "
                              "so that workers do not oversubscribe the cores)", positive),
    "connect_timeout_s": Key(float, 10.0, "seconds to wait for a scheduler to answer, and for a running scheduler "
                             "to have a worker, before the sweep is refused (batch jobs may wait in their queue "
                             "longer)", positive),
}

#: dask-jobqueue cluster classes by [cluster] kind
CLUSTER_KINDS = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "sge": "SGECluster", "lsf": "LSFCluster",
                 "htcondor": "HTCondorCluster", "oar": "OARCluster", "moab": "MoabCluster"}

CLUSTER = {
    "kind": Key(str, REQUIRED, f"the batch system: {', '.join(CLUSTER_KINDS)} (dask-jobqueue, pip install "
                "'lmesim[cluster]')", one_of(*CLUSTER_KINDS)),
    "jobs": Key(int, 1, "batch jobs to submit (each runs processes workers)", positive),
    "cores": Key(int, REQUIRED, "cores per job", positive),
    "memory": Key(str, REQUIRED, "memory per job, as the batch system takes it (e.g. \"16GB\")"),
    "processes": Key(int, 0, "workers per job, each running one variant on one thread (0: one per core)",
                     lambda v: None if v >= 0 else "must be >= 0"),
    "walltime": Key(str, "", "wall-time limit of a job (e.g. \"02:00:00\"; empty: the queue's default)"),
    "queue": Key(str, "", "queue or partition (empty: the default)"),
    "account": Key(str, "", "account or project to charge (empty: none)"),
    "job_directives": Key(list, [], "extra lines for the job script's header (e.g. \"--exclusive\")", _strings),
    "prologue": Key(list, [], "shell lines run before each worker starts (e.g. \"source ~/lmesim/.venv/bin/"
                    "activate\")", _strings),
}

#: the sweep.csv columns a parameter may not be named after
RESERVED_NAMES = ("variant", "status", "wall_time_s", "steps", "acceptable", "reused", "message", "run_dir")


def _check_overlaps(params: list[Parameter], common: list[Override], base: dict[str, Any], src: str) -> None:
    """Refuse two parameters on one value (any spelling: ``bc[ram]`` and ``bc[1]``, ``[-1]`` and ``[1]``, a
    table and one of its entries), and a parameter on a value that ``set`` / ``--set`` sets after it."""
    varied = [(p, key, concrete_steps(base, key)) for p in params for key in p.keys]
    for i, (p, key, steps) in enumerate(varied):
        for q, other, other_steps in varied[i + 1:]:
            n = min(len(steps), len(other_steps))
            if steps[:n] == other_steps[:n]:
                who = f"parameter {p.name!r}" + ("" if p is q else f" and parameter {q.name!r}")
                raise CaseError(f"{src}: {who} both set {key} and {other} (one value, or a table and its entry): "
                                "a value may be varied by one key only")
        for ov in common:
            fixed = concrete_steps(base, ov.path)
            if fixed[:len(steps)] == steps:  # the set value is the varied one, or inside it: the parameter would win
                raise CaseError(f"{src}: [[parameter]] {p.name!r} varies {key}, which [sweep] set or --set also sets "
                                f"({ov.path}): give it one way")


_CONSTRAINT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_:.\-]*)\s*(<=|>=|<|>)\s*(\S+)\s*$")
_OPS: dict[str, Callable[[float, float], bool]] = {"<": operator.lt, "<=": operator.le, ">": operator.gt,
                                                   ">=": operator.ge}


@dataclass(frozen=True)
class Constraint:
    """``metric op bound``: a condition an acceptable run meets."""

    metric: str
    op: str
    bound: float
    text: str

    def holds(self, metrics: dict[str, Any]) -> bool | None:
        """True or False; None when the run has no finite value of the metric."""
        value = metrics.get(self.metric)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            return None
        return bool(_OPS[self.op](value, self.bound))


@dataclass(frozen=True)
class Parameter:
    """One varied quantity: its key paths, and the values it takes (``shown``) and sets (``set``)."""

    name: str
    keys: tuple[str, ...]
    mode: str  # "values" (values and range) or "scale"
    shown: tuple[float | Any, ...]
    unit: str
    factor: float

    def overrides(self, value: Any, base: dict[str, Any]) -> list[Override]:
        """The overrides that give the parameter ``value`` on the base case ``base`` (parsed TOML)."""
        label = f"parameter {self.name!r} = {format_value(value)}"
        out = []
        for key in self.keys:
            if self.mode == "scale":
                set_value = _scaled(get_value(base, key, f"{label} ({key})"), value, f"{label} ({key})")
            elif isinstance(value, int | float) and not isinstance(value, bool) and self.factor != 1.0:
                set_value = value * self.factor
            else:
                set_value = copy.deepcopy(value)
            out.append(Override(key, set_value, f"{label} ({key} = {format_value(set_value)})"))
        return out


def _scaled(base: Any, factor: float, where: str) -> Any:
    """``base`` times ``factor``: a number, every number of a list, the values of a time table."""
    if isinstance(base, bool):
        raise OverrideError(f"{where}: a boolean cannot be scaled")
    if isinstance(base, int | float):
        return base * factor
    if isinstance(base, list):
        return [_scaled(v, factor, where) for v in base]
    if isinstance(base, dict) and "values" in base:
        return {**base, "values": _scaled(base["values"], factor, where)}
    raise OverrideError(f"{where}: {format_value(base)} is not a number, a list of numbers or a {{times_s, values}} "
                        "table: it cannot be scaled")


@dataclass
class Variant:
    """One run of the sweep: its name, the parameters' values, and the overrides that make it."""

    index: int
    name: str
    values: dict[str, Any]
    overrides: list[Override]
    case: Case | None = None


@dataclass
class Sweep:
    """A validated sweep file, expanded into its variants."""

    path: Path
    name: str
    description: str
    case_path: Path
    combine: str
    common: list[Override]
    parameters: list[Parameter]
    metrics: list[str]
    constraints: list[Constraint]
    variants: list[Variant]
    dask: dict[str, Any]
    cluster: dict[str, Any] | None
    raw: dict[str, Any] = field(default_factory=dict)

    def acceptable(self, metrics: dict[str, Any]) -> bool | None:
        """Whether every constraint holds (None: no constraints, or a metric is missing)."""
        if not self.constraints:
            return None
        verdicts = [c.holds(metrics) for c in self.constraints]
        if any(v is False for v in verdicts):
            return False
        return None if any(v is None for v in verdicts) else True


def _constraint(text: str, src: str, i: int) -> Constraint:
    m = _CONSTRAINT.match(text)
    if m is None:
        raise CaseError(f"{src}: [sweep] constraints[{i}] = {text!r} must read METRIC OP NUMBER (OP one of <, <=, >, "
                        ">=), e.g. \"upset_mm > 2\"")
    try:
        bound = float(m.group(3))
    except ValueError:
        raise CaseError(f"{src}: [sweep] constraints[{i}] = {text!r}: {m.group(3)!r} is not a number") from None
    if not math.isfinite(bound):
        raise CaseError(f"{src}: [sweep] constraints[{i}] = {text!r}: the bound must be finite")
    return Constraint(m.group(1), m.group(2), bound, text.strip())


def _parameter(table: Any, i: int, src: str, base: dict[str, Any], limit: int, limit_name: str) -> Parameter:
    where = f"[[parameter]] #{i + 1}"
    p = validate_table(table, PARAMETER, where, src)
    where = f"[[parameter]] {p['name']!r}"
    if (p["key"] is None) == (p["keys"] is None):
        raise CaseError(f"{src}: {where} needs key (one key path) or keys (a list of them)"
                        + (", not both" if p["key"] is not None else ""))
    keys = (p["key"],) if p["key"] is not None else tuple(p["keys"])
    if not keys:
        raise CaseError(f"{src}: {where} keys must not be empty")
    if len(set(keys)) != len(keys):
        raise CaseError(f"{src}: {where} keys names a key path twice")
    for key in keys:
        try:
            parse_path(key, f"{src}: {where} key {key!r}")
        except OverrideError as exc:
            raise CaseError(str(exc)) from None
    given = [k for k in ("values", "range", "scale") if p[k] is not None]
    if len(given) != 1:
        raise CaseError(f"{src}: {where} needs exactly one of values, range or scale"
                        + (f" (it gives {', '.join(given)})" if given else ""))
    if p["factor"] == 0.0 or not math.isfinite(p["factor"]):
        raise CaseError(f"{src}: {where} factor = {p['factor']!r} must be a finite number other than 0")
    if p["scale"] is not None:
        if p["factor"] != 1.0:
            raise CaseError(f"{src}: {where} factor applies to values and range, not to scale")
        for key in keys:  # the base value must be there to be scaled: say so now, not per variant
            try:
                _scaled(get_value(base, key, f"{src}: {where} scale of {key}"), 1.0, f"{src}: {where} scale of {key}")
            except OverrideError as exc:
                raise CaseError(str(exc)) from None
        shown: list[Any] = [float(v) for v in p["scale"]]
        mode = "scale"
    elif p["range"] is not None:
        r = p["range"]
        n = r["count"]
        if n > limit:  # before the values are made: a count of 1e9 took gigabytes
            raise CaseError(f"{src}: {where} range count = {n} gives more variants than {limit_name} = {limit}")
        shown = [float(r["start"])] if n == 1 else [r["start"] + (r["stop"] - r["start"]) * k / (n - 1)
                                                    for k in range(n)]
        mode = "values"
    else:
        shown = list(p["values"])
        mode = "values"
        if p["factor"] != 1.0 and any(isinstance(v, bool) or not isinstance(v, int | float) for v in shown):
            raise CaseError(f"{src}: {where} factor needs numbers in values")
    for v in shown:
        if isinstance(v, float) and not math.isfinite(v):
            raise CaseError(f"{src}: {where} value {v!r} must be finite")
    return Parameter(p["name"], keys, mode, tuple(shown), p["unit"], p["factor"])


def _combinations(params: list[Parameter], combine: str, src: str, limit: int,
                  limit_name: str) -> list[tuple[Any, ...]]:
    if combine == "list":
        sizes = {len(p.shown) for p in params}
        if len(sizes) > 1:
            raise CaseError(f"{src}: [sweep] combine = \"list\" needs as many values in every parameter (they have "
                            f"{', '.join(f'{p.name}: {len(p.shown)}' for p in params)})")
        count = sizes.pop()
    else:
        count = math.prod(len(p.shown) for p in params)
    if count > limit:
        raise CaseError(f"{src}: the sweep has {count} variants, more than {limit_name} = {limit} (raise it "
                        "if that many runs are meant)")
    if combine == "list":
        return list(zip(*(p.shown for p in params), strict=True))
    return list(itertools.product(*(p.shown for p in params)))


def load_sweep(path: str | Path, max_variants: int | None = None, validate_cases: bool = True,
               extra_set: list[str] | None = None) -> Sweep:
    """Read, validate and expand a sweep file.

    Parameters
    ----------
    path : the sweep file (TOML), or a shipped sweep's name (``examples/sweeps``)
    max_variants : a limit that replaces ``[sweep] max_variants``
    validate_cases : validate every variant's case (load_case), as the sweep does before it runs
    extra_set : ``PATH=VALUE`` overrides for every variant after ``[sweep] set`` (``lmesim sweep --set``)

    Raises
    ------
    CaseError
        one line naming the sweep file and key, or the parameter and value a variant's
        case refuses; nothing is written.
    """
    path = resolve_sweep(path)
    src = str(path)
    if not path.is_file():
        raise CaseError(f"{src}: sweep file not found" if not path.exists() else f"{src}: not a file")
    raw = read_toml(path)
    if "case" in raw and "sweep" not in raw:
        raise CaseError(f"{src}: this is a case file, not a sweep file (no [sweep]): run it with lmesim run")
    unknown = set(raw) - {"sweep", "parameter", "dask", "cluster"}
    if unknown:
        raise CaseError(f"{src}: unknown section [{sorted(unknown)[0]}] in a sweep file (it reads [sweep], "
                        "[[parameter]], [dask], [cluster])")
    if "sweep" not in raw:
        raise CaseError(f"{src}: missing section [sweep] (with name and case)" + (
            "; is this a case file? run it with lmesim run" if "case" in raw else ""))
    sweep = validate_table(raw["sweep"], SWEEP, "[sweep]", src)
    limit = sweep["max_variants"] if max_variants is None else max_variants
    candidate = path.parent / sweep["case"]
    named = "/" not in sweep["case"] and not sweep["case"].endswith(".toml")
    try:
        case_path = (candidate if candidate.is_file() or not named else resolve(sweep["case"])).resolve()
    except CaseError as exc:
        raise CaseError(f"{src}: [sweep] case = {sweep['case']!r}: {str(exc).split(': ', 1)[-1]}") from None
    if not case_path.is_file():
        raise CaseError(f"{src}: [sweep] case = {sweep['case']!r}: no such case file (relative to the sweep file) or "
                        "shipped example")
    base = read_toml(case_path)
    if "sweep" in base:
        raise CaseError(f"{src}: [sweep] case = {sweep['case']!r} is a sweep file, not a case")
    common = []
    for i, text in enumerate(sweep["set"]):
        try:
            ov = parse_assignment(text)
        except OverrideError as exc:
            raise CaseError(f"{src}: [sweep] set[{i}]: {str(exc).removeprefix('--set ')}") from None
        common.append(Override(ov.path, ov.value, f"[sweep] set[{i}] {ov.path}"))
    common += [parse_assignment(text) for text in (extra_set or [])]
    arrays = raw.get("parameter", [])
    if not isinstance(arrays, list) or not all(isinstance(t, dict) for t in arrays):
        raise CaseError(f"{src}: parameter must be an array of tables, written [[parameter]]")
    if not arrays:
        raise CaseError(f"{src}: no [[parameter]]: a sweep varies at least one key of the case")
    base_set = apply_overrides(copy.deepcopy(base), common) if common else base
    limit_name = "[sweep] max_variants" if max_variants is None else "--max-variants"
    params = [_parameter(t, i, src, base_set, limit, limit_name) for i, t in enumerate(arrays)]
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise CaseError(f"{src}: [[parameter]] name {next(n for n in names if names.count(n) > 1)!r} is used twice")
    for p in params:
        if p.name in RESERVED_NAMES or p.name in sweep["metrics"]:
            raise CaseError(f"{src}: [[parameter]] name {p.name!r} is a column of sweep.csv already (reserved: "
                            f"{', '.join(RESERVED_NAMES)}, and the metrics): choose another name")
    _check_overlaps(params, common, base_set, src)
    constraints = [_constraint(t, src, i) for i, t in enumerate(sweep["constraints"])]
    combos = _combinations(params, sweep["combine"], src, limit, limit_name)
    width = max(3, len(str(len(combos))))
    variants = []
    for k, combo in enumerate(combos):
        overrides = list(common)
        for p, v in zip(params, combo, strict=True):
            overrides += p.overrides(v, base_set)
        variants.append(Variant(k, f"v{k + 1:0{width}d}", dict(zip(names, combo, strict=True)), overrides))
    dask = validate_table(raw.get("dask", {}), DASK, "[dask]", src)
    cluster = validate_table(raw["cluster"], CLUSTER, "[cluster]", src) if "cluster" in raw else None
    if cluster is not None and dask["scheduler"]:
        raise CaseError(f"{src}: [dask] scheduler and [cluster] both say where to run: give one")
    if cluster is not None and dask["threads_per_worker"] != 1:  # dask-jobqueue: cores / processes task threads
        raise CaseError(f"{src}: [cluster] runs one thread per variant: [dask] threads_per_worker = "
                        f"{dask['threads_per_worker']} must be 1 there")
    out = Sweep(path, sweep["name"], sweep["description"], case_path, sweep["combine"], common, params,
                list(sweep["metrics"]), constraints, variants, dask, cluster, raw)
    if validate_cases:
        from lmesim.app.runner import prepare_named

        for variant in variants:
            try:  # the checks of lmesim check but the basis (about 0.03 s a variant of the shipped weld)
                variant.case = load_case(case_path, variant.overrides)
                prepare_named(variant.case, build_basis=False)
            except InputError as exc:
                values = ", ".join(f"{k} = {format_value(v)}" for k, v in variant.values.items())
                raise CaseError(f"{src}: variant {variant.name} ({values}): {exc}") from None
    return out
