"""How a kernel is compiled and cached: :func:`kernel`, ``numba.njit(cache=True)`` with what
numba's own caching lacks for this package.

- Every kernel's cache entry is stamped with a hash of the whole package (:class:`_PackageStamp`),
  so a change anywhere recompiles everything that may call it.
- Processes that start together compile each kernel once (:func:`_compile_lock`).
- A callee that only kernels call is compiled without a Python entry (``kernel(entry=False)``),
  and no kernel has numba's C-ABI wrapper: both were compiled for nothing.
- What a compile builds and how a cached kernel loads: :mod:`planners.kernels.libraries`.
"""

from __future__ import annotations

import contextlib
import hashlib
from pathlib import Path

from numba import njit
from numba.core import caching

from planners.kernels.libraries import kernel_compile, load_without_refresh

try:
    import fcntl
except ImportError:  # not POSIX: no cross-process lock, each process compiles for itself
    fcntl = None

KERNELS_DIR = Path(__file__).resolve().parent


def _package_stamp() -> bytes:
    """A hash of every kernel module's source: the freshness stamp of each cached kernel."""
    h = hashlib.sha256()
    for path in sorted(KERNELS_DIR.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.digest()


_STAMP = _package_stamp()


class _PackageStamp:
    """numba stamps a cached function with its own file's hash, so a change to a callee in
    another file (world.query calls distance.capsule_obstacle) would leave the caller's cached
    machine code stale. Kernels are stamped with the whole package's hash instead: any change
    to any kernel module recompiles them all."""

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve().parent != KERNELS_DIR:
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self):
        return _STAMP


def _numba(name: str):
    """A name of numba's caching module (numba < 0.62 spelt these with a leading underscore)."""
    return getattr(caching, name, None) or getattr(caching, "_" + name)


_LOCATORS = [
    type(f"Package{name}", (_PackageStamp, _numba(name)), {"__module__": __name__})
    for name in ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
]
_numba("CacheImpl")._locator_classes[:0] = _LOCATORS


_held: set[str] = set()  # the compile locks this process holds


@contextlib.contextmanager
def _compile_lock(dispatcher):
    """An exclusive lock on a kernel's cache entry for the time it is compiled, shared by every
    process on the machine: several workers that start together (armsim run's, a sweep's)
    compile each kernel once, the others waiting and then loading it from the cache. Within a
    process it is taken once (:data:`_held`): a recursive kernel compiles itself while its
    lock is held, and a second ``flock`` on the same file from the same process would wait on
    the first forever."""
    path = Path(dispatcher._cache._cache_path) / f"{dispatcher.py_func.__qualname__}.lock"
    key = str(path)
    if fcntl is None or key in _held:  # no lock here; or this process compiles it already
        yield
        return
    try:
        handle = open(path, "a")
    except OSError:
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        _held.add(key)
        try:
            yield
        finally:
            _held.discard(key)
            fcntl.flock(handle, fcntl.LOCK_UN)


class _KernelsOnly:
    """The Python face of a kernel compiled without a Python entry (``kernel(entry=False)``):
    numba would call the missing entry and crash the process; this raises instead."""

    def __call__(self, *args, **kwargs):
        f = self.py_func
        raise TypeError(
            f"{f.__module__}.{f.__qualname__} is compiled to be called by other kernels only "
            "(kernel(entry=False)): it has no Python entry"
        )


_KERNELS_ONLY: dict[type, type] = {}


def _kernels_only(dispatcher) -> None:
    """Give ``dispatcher`` the face of :class:`_KernelsOnly` (its class becomes a subclass of
    its own that adds only ``__call__``): compiled code calls it as before."""
    base = type(dispatcher)
    cls = _KERNELS_ONLY.get(base)
    if cls is None:
        cls = _KERNELS_ONLY[base] = type(f"KernelsOnly{base.__name__}", (_KernelsOnly, base), {})
    dispatcher.__class__ = cls


def kernel(fn=None, *, refcounts: bool = True, entry: bool = True, **options):
    """``numba.njit(cache=True, **options)``, compiling under a lock shared across processes
    (:func:`_compile_lock`), building only the machine code that runs and loading from the
    cache fast (:mod:`planners.kernels.libraries`); every kernel of this package is one.

    ``refcounts=False`` is for a callee that allocates nothing and returns no array: numba
    then emits no reference counting in it (its ``_nrt`` option). With it, every array a call
    passes, and every array field of a tuple it reads (a chain's, a world's), cost an atomic
    increment and decrement per call: measured, the arm's pose (frames, tool, capsules) took
    0.63 us a configuration through its callees, 0.32 us written out in the caller's loop.

    ``entry=False`` is for a callee that only other kernels call: numba then builds no Python
    entry for it (its ``no_cpython_wrapper`` option), the code that unboxes every argument
    from Python objects (a chain's or a world's tuple of arrays: hundreds of instructions),
    and calling it from Python raises TypeError. Every such callee built one, optimised it
    and compiled it to machine code for nothing: measured on an empty cache,
    every group of :mod:`planners.warmup` and the renderer's in one process took 48.9 and 55.2
    CPU-s with them, 41.2 and 45.9 without (alternating runs). Tests reach such a callee
    through a compiled caller of their own (``tests/kernel_entry.py``)."""

    if not refcounts:
        options["_nrt"] = False
    if not entry:
        options["no_cpython_wrapper"] = True
    # No C-ABI wrapper (numba builds one for every function, for first-class function values:
    # none of these is passed as one): 41.9 / 44.7 -> 39.3 / 40.6 CPU-s for the same warm-up.
    options.setdefault("no_cfunc_wrapper", True)

    def wrap(f):
        dispatcher = njit(cache=True, **options)(f)
        if not entry:
            _kernels_only(dispatcher)
        load_without_refresh(dispatcher._cache)
        compile_now = dispatcher.compile

        def compile(sig):
            if dispatcher.overloads.get(tuple(sig)) is not None:  # already in this process
                return compile_now(sig)
            with kernel_compile(), _compile_lock(dispatcher):
                return compile_now(sig)  # loads the entry if another process just wrote it

        dispatcher.compile = compile
        return dispatcher

    return wrap if fn is None else wrap(fn)
