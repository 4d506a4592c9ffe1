"""The first run after an install says that numba compiles its kernels (issue 15 B.6).

A first ``lmesim check`` of a coupled case took 67 s with no output while numba compiled
lmesim's kernels. :func:`lmesim.core.jit.load_numba` now logs at INFO "compiling numba
kernels on first use (about a minute, once ...)" when none of lmesim's caching kernels has
an index file in numba's cache. Checked without a compile: numba's cache is pointed at an
empty directory (``NUMBA_CACHE_DIR``) and only the dispatchers are built; and with a fake
for the cache look-up, the line is absent once some index exists.
"""

from __future__ import annotations

import os
import subprocess
import sys
from types import SimpleNamespace

from lmesim.core import jit

NOTICE = "compiling numba kernels on first use"

LOAD = """
import logging, sys
logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")
from lmesim.core import jit
import lmesim.basis.kernels, lmesim.assembly.scatter, lmesim.materials.update  # noqa: F401
if sys.argv[1] == "fake-cached":
    jit.uncached_kernels = lambda dispatchers: (5, len(dispatchers))  # some kernels are in the cache
jit.load_numba()
"""


def _load(tmp_path, mode: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "LMESIM_KERNELS"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba-cache")  # empty: as after an install
    return subprocess.run([sys.executable, "-c", LOAD, mode], env=env, capture_output=True, text=True, timeout=300,
                          check=True)


def test_an_empty_numba_cache_is_announced_at_info(tmp_path):
    out = _load(tmp_path, "empty")
    lines = [line for line in out.stderr.splitlines() if NOTICE in line]
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith("INFO lmesim.core.jit:") and "about a minute" in lines[0]
    assert not (tmp_path / "numba-cache").exists() or not any((tmp_path / "numba-cache").rglob("*.nbi"))


def test_no_notice_when_kernels_are_cached(tmp_path):
    out = _load(tmp_path, "fake-cached")
    assert NOTICE not in out.stderr, out.stderr


def _dispatcher(path):
    return SimpleNamespace(_cache=SimpleNamespace(_cache_file=SimpleNamespace(_index_path=str(path))))


def test_uncached_kernels_counts_missing_index_files(tmp_path):
    present = tmp_path / "k.present-1.py311.nbi"
    present.write_text("")
    kernels = [_dispatcher(present), _dispatcher(tmp_path / "k.absent-2.py311.nbi"),
               SimpleNamespace(_cache=SimpleNamespace()),  # cache=False: numba's NullCache has no file
               object()]  # an intrinsic
    assert jit.uncached_kernels(kernels) == (1, 2)
    assert jit.uncached_kernels([]) == (0, 0)
