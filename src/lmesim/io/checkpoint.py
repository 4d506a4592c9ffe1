"""Checkpoints: the state of a run between two steps, written atomically, read back on ``--restart``.

A checkpoint is one file in the run directory, ``checkpoint_<step:08d>.npz``: the arrays
of the analysis's :meth:`~lmesim.analyses.base.Analysis.checkpoint_state` as ``.npy``
members, and a ``__meta__`` member holding JSON (UTF-8 bytes) with

* ``format`` (:data:`FORMAT`), ``lmesim_version``, ``analysis``, ``case`` (its name),
* ``case_hash`` (:func:`case_hash`) and ``case_file_sha256`` (of the file's bytes; for
  information only, not checked),
* ``step``, ``time_s`` (s), ``history_rows`` (rows of history.csv after its header),
  ``frames`` (field frames written), ``framed_step`` (the last step with a frame),
  ``wall_time_s`` (wall time of the run up to the checkpoint, over every restart, s),
  ``written_at`` (ISO 8601, local time),
* ``scalars`` ({name: float | int | str} of the state) and ``arrays`` (the member names).

Meta and arrays share one zip file, so they are replaced together: a checkpoint is
written to ``<name>.tmp`` in the run directory, flushed and fsynced, then renamed over
(:func:`os.replace`); the zip CRCs detect a file damaged later. The newest ``keep``
checkpoints are kept.

Reading refuses (:class:`CheckpointError`, an input error: one line, exit code 2) a run
directory without a checkpoint, a corrupt or truncated file, and a checkpoint of another
format, lmesim version, analysis or case.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import logging
import os
import pickle
import re
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lmesim import __version__
from lmesim.analyses.base import CheckpointValue
from lmesim.core.case import Case
from lmesim.core.errors import InputError

log = logging.getLogger(__name__)

#: Version of the file layout; a checkpoint of another layout is refused.
FORMAT = 1
PREFIX, SUFFIX = "checkpoint_", ".npz"
_NAME = re.compile(r"^checkpoint_(\d{8})\.npz$")
_META = "__meta__"
#: Sections left out of the case hash: they change how often checkpoints are written, not the results.
UNHASHED_SECTIONS = ("checkpoint",)
#: Keys left out of the case hash, by section (they change no result and no file that restart keeps).
UNHASHED_KEYS = {"output": ("plots",)}
_REQUIRED_META = {"format": int, "lmesim_version": str, "analysis": str, "case_hash": str, "step": int,
                  "time_s": float, "history_rows": int, "frames": int, "framed_step": int,
                  "wall_time_s": float, "scalars": dict, "arrays": list}


class CheckpointError(InputError):
    """A checkpoint is missing, corrupt, or belongs to another case, analysis or lmesim version."""


@dataclass
class Checkpoint:
    """A checkpoint read back: its file, its metadata and the analysis state ({name: value})."""

    path: Path
    meta: dict[str, Any]
    state: dict[str, CheckpointValue]

    @property
    def step(self) -> int:
        return int(self.meta["step"])

    @property
    def time_s(self) -> float:
        return float(self.meta["time_s"])


def checkpoint_name(step: int) -> str:
    """File name of the checkpoint after ``step``."""
    return f"{PREFIX}{step:08d}{SUFFIX}"


def checkpoint_paths(root: str | Path) -> list[Path]:
    """The checkpoints in a run directory, oldest (lowest step) first."""
    root = Path(root)
    if not root.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in root.iterdir() if (m := _NAME.match(p.name)) and p.is_file()]
    return [p for _, p in sorted(found)]


def _sha256_file(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, set | frozenset):
        return sorted(obj)
    raise TypeError(f"not hashable as case content: {type(obj).__name__}")


def case_hash(case: Case) -> str:
    """SHA-256 of everything in a validated case that affects the results.

    Hashed: every section after validation (defaults filled, overrides applied, presets
    resolved), the ``[[bc]]``, ``[[probe]]`` and ``[[variant]]`` lists, and the bytes of
    the mesh file named by ``[geometry] file`` (its content, not its path, so a moved
    directory still restarts). Not hashed: the case file's text itself (comments and
    layout change no result), the ``[checkpoint]`` section and ``[output] plots``.
    """
    sections: dict[str, Any] = {}
    for name, table in case.sections.items():
        if name in UNHASHED_SECTIONS:
            continue
        sections[name] = {k: v for k, v in table.items() if k not in UNHASHED_KEYS.get(name, ())}
    geometry = sections.get("geometry")
    if geometry and geometry.get("file"):
        mesh = Path(geometry["file"])
        mesh = mesh if mesh.is_absolute() else case.path.parent / mesh
        try:
            geometry["file"] = {"sha256": _sha256_file(mesh)}
        except OSError as exc:
            raise CheckpointError(f"{case.src}: [geometry] file {mesh}: cannot be read ({exc.strerror})") from None
    payload = _as_floats({"sections": sections, "bcs": case.bcs, "probes": case.probes, "variants": case.variants})
    text = json.dumps(payload, sort_keys=True, default=_json_default, allow_nan=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _as_floats(obj: Any) -> Any:
    """Integers as floats (a case that writes -175 runs as one that writes -175.0: one hash)."""
    if isinstance(obj, bool):
        return obj
    if isinstance(obj, int):
        return float(obj)
    if isinstance(obj, dict):
        return {k: _as_floats(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_as_floats(v) for v in obj]
    return obj


def case_file_sha256(case: Case) -> str | None:
    """SHA-256 of the case file's bytes (None when it cannot be read)."""
    try:
        return _sha256_file(case.path)
    except OSError:
        return None


def _split_state(state: dict[str, CheckpointValue]) -> tuple[dict[str, np.ndarray], dict[str, float | int | str]]:
    arrays: dict[str, np.ndarray] = {}
    scalars: dict[str, float | int | str] = {}
    for name, value in state.items():
        if not isinstance(name, str) or not name or "/" in name or name.startswith("__"):
            raise ValueError(f"checkpoint state name {name!r}: use a plain name (no '/', not starting with '__')")
        if isinstance(value, np.ndarray):
            if value.dtype == object:
                raise ValueError(f"checkpoint state {name!r}: object arrays cannot be stored")
            arrays[name] = value
        elif isinstance(value, bool | np.bool_):
            raise ValueError(f"checkpoint state {name!r}: store a flag as an int")
        elif isinstance(value, np.generic):
            scalars[name] = value.item()
        elif isinstance(value, int | float | str):
            scalars[name] = value
        else:
            raise ValueError(f"checkpoint state {name!r}: {type(value).__name__} is not an array, number or string")
    return arrays, scalars


def _fsync_dir(root: Path) -> None:
    """Make a rename durable (POSIX); a file system that cannot open directories is left as it is."""
    try:
        fd = os.open(root, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


class CheckpointWriter:
    """Writes a run's checkpoints atomically and keeps the newest ``keep``.

    Parameters
    ----------
    root : the run directory
    keep : checkpoints kept (>= 1)
    own : records a file (relative to ``root``) in the run's manifest before it is written
    existing : checkpoints already there that this run owns (on a restart); only files
        this writer knows of are ever removed
    """

    def __init__(self, root: str | Path, keep: int, own: Callable[[str], None],
                 existing: list[Path] | None = None):
        self.root = Path(root)
        self.keep = max(1, int(keep))
        self.own = own
        self.written: list[Path] = list(existing or [])

    def write(self, meta: dict[str, Any], state: dict[str, CheckpointValue]) -> Path:
        """Write one checkpoint (``meta`` needs at least ``step``); returns its path."""
        arrays, scalars = _split_state(state)
        full = {**meta, "format": FORMAT, "lmesim_version": __version__, "scalars": scalars,
                "arrays": sorted(arrays), "written_at": datetime.datetime.now().astimezone().isoformat()}
        blob = np.frombuffer(json.dumps(full, allow_nan=True).encode(), dtype=np.uint8)
        name = checkpoint_name(int(meta["step"]))
        target, tmp = self.root / name, self.root / f"{name}.tmp"
        self.own(name)
        self.own(tmp.name)  # so that a write cut short is still removed when the directory is reused
        with open(tmp, "wb") as f:
            np.savez(f, **{_META: blob}, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
        _fsync_dir(self.root)
        self.written = [p for p in self.written if p != target] + [target]
        for old in self.written[:-self.keep]:
            old.unlink(missing_ok=True)
        self.written = self.written[-self.keep:]
        log.debug("checkpoint %s (step %d, t = %.6g s)", target, meta["step"], meta.get("time_s", float("nan")))
        return target


def read_checkpoint(path: str | Path) -> Checkpoint:
    """Read one checkpoint file; CheckpointError when it is corrupt, truncated or of another layout."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            if not hasattr(z, "files") or _META not in z.files:
                raise ValueError("no metadata")
            meta = json.loads(bytes(z[_META]).decode("utf-8"))
            arrays = {k: z[k] for k in z.files if k != _META}
    except FileNotFoundError:
        raise CheckpointError(f"{path}: checkpoint not found") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, pickle.UnpicklingError,
            UnicodeDecodeError) as exc:
        raise CheckpointError(f"{path}: corrupt or truncated checkpoint ({type(exc).__name__}: "
                              f"{str(exc).splitlines()[0] if str(exc) else 'unreadable'})") from None
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path}: corrupt checkpoint (its metadata is not a table)")
    for key, kind in _REQUIRED_META.items():
        value = meta.get(key)
        ok = isinstance(value, kind) and not isinstance(value, bool)
        if kind is float:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
        if not ok:
            raise CheckpointError(f"{path}: corrupt checkpoint (metadata {key} = {value!r})")
    if meta["format"] != FORMAT:
        raise CheckpointError(f"{path}: checkpoint format {meta['format']}, this lmesim reads format {FORMAT}: "
                              "run without --restart")
    if sorted(arrays) != sorted(meta["arrays"]):
        raise CheckpointError(f"{path}: corrupt checkpoint (arrays {sorted(arrays)}, metadata lists "
                              f"{sorted(meta['arrays'])})")
    if min(meta["step"], meta["history_rows"], meta["frames"]) < 0:
        raise CheckpointError(f"{path}: corrupt checkpoint (negative step, row or frame count)")
    return Checkpoint(path, meta, {**meta["scalars"], **arrays})


def latest_checkpoint(root: str | Path, case: Case, analysis: str) -> Checkpoint:
    """The newest checkpoint of ``root``, checked against this case, analysis and lmesim version.

    Raises
    ------
    CheckpointError
        no checkpoint (or no run directory), a corrupt newest checkpoint (the message
        names an older one to fall back on), or one of another version, analysis or case.
    """
    root = Path(root)
    paths = checkpoint_paths(root)
    if not paths:
        raise CheckpointError(f"no checkpoint in {root}: run without --restart")
    path = paths[-1]
    try:
        ck = read_checkpoint(path)
    except CheckpointError as exc:
        if len(paths) > 1:
            raise CheckpointError(f"{exc}; move it away to restart from the previous one, {paths[-2].name}") from None
        raise
    meta = ck.meta
    if meta["lmesim_version"] != __version__:
        raise CheckpointError(f"{path}: written by lmesim {meta['lmesim_version']}, this is lmesim {__version__}: "
                              f"restart with lmesim {meta['lmesim_version']} or run without --restart")
    if meta["analysis"] != analysis:
        raise CheckpointError(f"{path}: a checkpoint of the {meta['analysis']} analysis, the case runs the "
                              f"{analysis} analysis: run without --restart")
    if meta["case_hash"] != case_hash(case):
        raise CheckpointError(f"{path}: written for another case ({case.src} or a file it reads changed since "
                              f"the checkpoint, in a key that affects the results or a default that filled one): "
                              f"run without --restart")
    return ck
