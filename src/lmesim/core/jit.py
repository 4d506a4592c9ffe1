"""numba's ``njit``, ``prange`` and ``intrinsic``, deferred until a kernel is first called.

Importing numba and initialising its CPU target costs about 0.5 s per process, more
than the whole solve of a small run, which runs on numpy twins of the kernels instead
(:func:`use_numba`). The kernel modules therefore decorate with this module's
:func:`njit` and :func:`intrinsic`: decorating only records the function, and numba is
imported at the first call of any recorded kernel. That call turns every recorded
function into its numba dispatcher (same options, same cache files) and puts the
dispatchers, and ``numba.prange`` for this module's placeholder, into the globals of
every loaded ``lmesim`` module, so that kernels calling kernels compile exactly as with
numba's own decorators. Once numba is loaded, :func:`njit` returns numba dispatchers
directly. A recorded kernel held elsewhere (a test's ``from ... import kernel``) keeps
working: it forwards calls and attributes (``py_func``, ``signatures``) to its dispatcher.

Where both exist, :func:`use_numba` chooses: in ``auto`` mode the numpy twins below a
size (:data:`SMALL_PAIRS` point-node pairs), numba above. The choice is made where the
objects that hold kernels are built (a basis evaluation, a sparsity pattern), so it is
fixed for a run and the same in every process. :func:`kernel_policy` sets the mode for
a block (an analysis whose kernels run at every Newton iteration prepares under
``numba``: there numba's start-up is paid back and the twins' 2-8x slower calls are not);
the environment variable ``LMESIM_KERNELS`` = ``numba`` or ``numpy`` overrides both
(tests and comparisons); ``auto`` there is the same as unset. :func:`record_kernels`
collects the choices a run made (summary.json ``kernels``).

When numba is loaded and none of lmesim's caching kernels has an index file in numba's
cache (the first run after an install, or after ``make clean-cache``), an INFO line says
that the kernels compile now, about a minute, once: that first run is otherwise silent.
"""

from __future__ import annotations

import functools
import logging
import os
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

from lmesim.core.errors import InputError

log = logging.getLogger(__name__)

#: Point-node pairs (shape-function entries) below which the numpy twins run instead of
#: numba in ``auto`` mode. Whole linear runs are faster with the twins up to 2.5e5 pairs
#: and slower from about 5e5 (numba's start-up is 0.5 s; measured by the review of issue
#: 9); in a process where numba is loaded already the LME twin alone costs 0.13 s more at 1.4e5.
SMALL_PAIRS = 150_000
KERNEL_CHOICES = ("auto", "numba", "numpy")

_recorded: list[_Deferred] = []
_numba: Any = None
_loading = threading.Lock()  # two threads' first kernel calls: one loads, the other waits
_policy: ContextVar[str] = ContextVar("lmesim_kernel_policy", default="auto")
_usage: ContextVar[set[str] | None] = ContextVar("lmesim_kernel_usage", default=None)


class _PrangePlaceholder:
    """Stands for ``numba.prange`` until numba is loaded (a plain ``range`` if called from Python)."""

    def __call__(self, *args: int) -> range:
        return range(*args)


prange: Any = _PrangePlaceholder()


class _Deferred:
    """A function to be handed to a numba decorator at the first call of any deferred kernel."""

    def __init__(self, func: Callable, make: Callable[[Any, Callable], Any]):
        self.py_func = func
        self._make = make
        self._compiled: Any = None
        functools.update_wrapper(self, func)
        _recorded.append(self)

    @property
    def compiled(self) -> Any:
        """The numba object (dispatcher or intrinsic), numba imported on first use."""
        if self._compiled is None:
            load_numba()
        return self._compiled

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.compiled(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.compiled, name)

    def __repr__(self) -> str:
        state = "loaded" if self._compiled is not None else "not loaded yet"
        return f"<deferred numba kernel {self.py_func.__module__}.{self.py_func.__qualname__} ({state})>"


def njit(*args: Any, **options: Any) -> Any:
    """``numba.njit`` (with or without options), deferred until numba is loaded."""
    def decorate(func: Callable) -> Any:
        if _numba is not None:
            return _numba.njit(**options)(func)
        return _Deferred(func, lambda numba, f: numba.njit(**options)(f))

    if len(args) == 1 and callable(args[0]) and not options:
        return decorate(args[0])
    if args:
        raise TypeError("lmesim.core.jit.njit takes options as keywords only (no signatures)")
    return decorate


def intrinsic(func: Callable) -> Any:
    """``numba.extending.intrinsic``, deferred until numba is loaded."""
    if _numba is not None:
        from numba.extending import intrinsic as numba_intrinsic

        return numba_intrinsic(func)
    return _Deferred(func, lambda numba, f: numba.extending.intrinsic(f))


def numba_loaded() -> bool:
    """Whether the deferred kernels have been handed to numba in this process."""
    return _numba is not None


def load_numba() -> None:
    """Import numba and turn every recorded function into its numba object (idempotent)."""
    with _loading:
        _load_numba()


def _load_numba() -> None:
    global _numba, prange
    if _numba is not None:
        return
    import numba
    import numba.extending  # noqa: F401  (for intrinsic)

    for deferred in _recorded:
        deferred._compiled = deferred._make(numba, deferred.py_func)
    missing, cached = uncached_kernels([d._compiled for d in _recorded])
    if cached and missing == cached:  # the first run after an install (or make clean-cache): about a minute
        log.info("compiling numba kernels on first use (about a minute, once: they are cached afterwards)")
    else:  # kernels a run never called have no cache entry either: only a note
        log.debug("numba loaded: %d of %d caching kernels not compiled into the cache yet", missing, cached)
    swap = {id(d): d._compiled for d in _recorded}
    placeholder = prange
    for name, module in list(sys.modules.items()):
        if module is None or not (name == "lmesim" or name.startswith("lmesim.")):
            continue
        namespace = vars(module)
        for key, value in list(namespace.items()):
            if value is placeholder:
                namespace[key] = numba.prange
            elif isinstance(value, _Deferred):
                namespace[key] = swap[id(value)]
    prange = numba.prange
    _recorded.clear()
    _numba = numba


def uncached_kernels(dispatchers: list[Any]) -> tuple[int, int]:
    """(how many of the caching dispatchers have no index file in numba's cache yet, how many cache).

    A dispatcher built with ``cache=True`` knows where its index file goes (in-tree
    ``__pycache__`` or ``NUMBA_CACHE_DIR``); one without it, or an intrinsic, is not counted.
    """
    missing = cached = 0
    for obj in dispatchers:
        path = getattr(getattr(getattr(obj, "_cache", None), "_cache_file", None), "_index_path", None)
        if not isinstance(path, str):
            continue
        cached += 1
        missing += not os.path.exists(path)
    return missing, cached


@contextmanager
def kernel_policy(choice: str) -> Iterator[None]:
    """Within the block, :func:`use_numba` follows ``choice`` (auto, numba, numpy) unless LMESIM_KERNELS is set."""
    if choice not in KERNEL_CHOICES:
        raise ValueError(f"kernel policy {choice!r} must be one of {', '.join(KERNEL_CHOICES)}")
    token = _policy.set(choice)
    try:
        yield
    finally:
        _policy.reset(token)


def kernel_choice() -> str:
    """The mode in force: ``LMESIM_KERNELS`` if set, else the :func:`kernel_policy` (default auto).

    A bad ``LMESIM_KERNELS`` is an InputError naming it.
    """
    raw = os.environ.get("LMESIM_KERNELS", "")
    choice = raw.strip().lower()
    if choice not in KERNEL_CHOICES + ("",):
        raise InputError(f"environment variable LMESIM_KERNELS = {raw!r} must be one of "
                         f"{', '.join(KERNEL_CHOICES)}")
    return _policy.get() if choice in ("", "auto") else choice  # auto: as unset, the policy decides


def use_numba(work: int, small: int = SMALL_PAIRS) -> bool:
    """Whether a kernel runs numba (else its numpy twin): in auto mode, ``work`` (point-node pairs) >= ``small``.

    Inside :func:`record_kernels` the answer is recorded ("numba" or "numpy").
    """
    choice = kernel_choice()
    numba = choice == "numba" if choice != "auto" else work >= small
    used = _usage.get()
    if used is not None:
        used.add("numba" if numba else "numpy")
    return numba


@contextmanager
def record_kernels(into: set[str] | None = None) -> Iterator[set[str]]:
    """Within the block, every :func:`use_numba` choice adds "numba" or "numpy" to the yielded set (``into``).

    The runner records a run's choices this way for summary.json (``kernels``). Kernels
    without numpy twins (the constitutive update, the coupled body) are numba always and
    make no choice.
    """
    used = set() if into is None else into
    token = _usage.set(used)
    try:
        yield used
    finally:
        _usage.reset(token)
