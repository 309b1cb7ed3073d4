"""Compiled inner loops (numba), one module per concept, each imported by the module that uses it.

Planning calls forward kinematics, the IK error and its Jacobian, and capsule distances tens of
thousands of times on small batches, where numpy's per-call overhead (~1 us a ufunc) is most of
the cost. Each rule is written once, as a scalar numba function, and looped over the batch in
compiled code; the numpy-facing modules (:mod:`planners.kinematics`, :mod:`planners.collision`,
:mod:`planners.ik`, :mod:`planners.transforms`, ...) shape the arrays and call these. No
``fastmath``: the arithmetic is IEEE, as numpy's.

=================  ===========================================================================
module             concept
=================  ===========================================================================
``chain``          a serial chain (:class:`~planners.kernels.chain.Chain`): frames, tool, Jacobian
``rotation``       rigid transforms, the rotation log, slerp
``ik``             the IK error (Eq. 5), its Jacobian and the projected Levenberg-Marquardt
``line``           straight Cartesian lines tracked by IK
``distance``       point, segment, box and cylinder distances
``world``          the world query (:class:`~planners.kernels.world.World`): every distance
``minima``         a trajectory's smallest distances per segment, by branch and bound
``rrt``            the RRT-Connect with shortcuts, every edge certified free
``quintic``        exact peaks of quintics and their tightest duration
``swarm``          the swarm's update (PSO steps 4-6)
``topp``           the time-optimal law's reachability analysis (TOPP-RA)
=================  ===========================================================================

Arrays travel into compiled code as small NamedTuples (``Chain``, ``World``) instead of long
positional lists. Inside hot loops entries are read one by one, never through slices: a slice
of an array costs a reference-count round trip (two atomic operations), and with them the
world query took twice as long (105 against 50 ms for 20,000 Puma configurations, exact
distances). Shared callees are never handed literal constants (numba types a literal ``0`` or
``True`` apart from an ``int64`` or ``bool`` and compiles the callee again).
Conventions: transforms are 4x4 row-major. Compiled code is cached on disk (``cache=True``):
only the first run on a machine compiles it; every kernel's cache entry is stamped with a hash
of the whole package (below), so a change anywhere recompiles everything that may call it.

Threads. Every kernel is serial and releases the GIL (``nogil``); none uses numba's
``parallel=True``, so no threading layer (TBB, OpenMP, workqueue) is ever started: a process
forked after planning is safe, and kernels never spin or oversubscribe cores under load.
Measured on the two demos: numba's TBB layer on two threads planned 20 % faster alone, but
under load it waits for its slowest thread, and GNU OpenMP (what a venv fell back to) aborted
forked children; its ``parallel=True`` wrappers were also half of the first run's 48 s of
compilation (all serial: 25 s). Large batches (a suite's or benchmark's thousand IK targets)
are split across Python threads per call by :func:`map_blocks` (:func:`set_threads`; 1 in
armsim's worker processes, which already fill the cores).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from numba import njit
from numba.core import caching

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


@contextlib.contextmanager
def _compile_lock(dispatcher):
    """An exclusive lock on a kernel's cache entry for the time it is compiled, shared by every
    process on the machine: several workers that start together (armsim run's, a sweep's)
    compile each kernel once, the others waiting and then loading it from the cache."""
    path = Path(dispatcher._cache._cache_path) / f"{dispatcher.py_func.__qualname__}.lock"
    try:
        handle = open(path, "a")
    except OSError:
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _load_without_refresh(cache) -> None:
    """Let ``cache`` (a kernel's ``numba`` disk cache) load a cached kernel without first
    refreshing the target context. numba's own ``load_overload`` refreshes it on every load,
    which on a process's first load imports and installs every typing and lowering registry
    numba has (its random, typed-dict, polynomial, datetime ... implementations): 0.21 of the
    0.33 s a fresh ``armsim run`` spent loading its 12 kernels (cProfile). Only compiling uses
    the registries, and numba's compiler refreshes the context itself before it compiles; the
    cached machine code needs only the runtime (NRT: its allocator's symbols), initialised here.
    Where numba's cache lacks the two methods this relies on (another release), its own
    ``load_overload`` stays."""
    guard = getattr(cache, "_guard_against_spurious_io_errors", None)
    load = getattr(cache, "_load_overload", None)
    try:
        from numba.core.runtime import rtsys
    except ImportError:
        return
    if guard is None or load is None:
        return

    def load_overload(sig, target_context):
        with _signals_held():
            rtsys.initialize(target_context)  # once per process (later calls return at once)
            # None where the guard swallowed an I/O error: numba then compiles, as it would.
            with guard():
                return load(sig, target_context)

    cache.load_overload = load_overload


_HELD = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM held back from the main thread for the few milliseconds a cached
    kernel takes to load, and delivered when it is done. Python runs a signal's handler
    between bytecodes, and a Ctrl-C whose exception lands between llvmlite's call that hands a
    module to the JIT and the line that marks it handed over left a module with two owners:
    "free(): double free detected" as the interrupted process exited (found by signalling
    armsim run 200 times at 0.9-1.25 s; tests/test_kernels.py holds the order). Not around
    compiling, which takes seconds: Ctrl-C must stay prompt there."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)  # a held signal is delivered now


def kernel(fn=None, **options):
    """``numba.njit(cache=True, **options)``, compiling under a lock shared across processes
    (:func:`_compile_lock`) and loading from the cache without numba's registries
    (:func:`_load_without_refresh`); every kernel of this package is one."""

    def wrap(f):
        dispatcher = njit(cache=True, **options)(f)
        _load_without_refresh(dispatcher._cache)
        if fcntl is None:
            return dispatcher
        compile_now = dispatcher.compile

        def compile(sig):
            if dispatcher.overloads.get(tuple(sig)) is not None:  # already in this process
                return compile_now(sig)
            with _compile_lock(dispatcher):
                return compile_now(sig)  # loads the entry if another process just wrote it

        dispatcher.compile = compile
        return dispatcher

    return wrap if fn is None else wrap(fn)

_threads: int | None = None


def as_input(a, dtype=float) -> np.ndarray:
    """``a`` as the kernels take arrays: contiguous, writable, of ``dtype`` (a copy where it is
    not already). A read-only or strided array is another type to numba, and would compile the
    kernel a second time."""
    a = np.ascontiguousarray(a, dtype=dtype)
    return a if a.flags.writeable else a.copy()


def set_threads(n: int | None) -> None:
    """Threads for :func:`map_blocks` (None: one per usable core)."""
    global _threads
    _threads = None if n is None else max(1, int(n))


def get_threads() -> int:
    """Threads :func:`map_blocks` uses (``ARMSIM_THREADS`` if set, else :func:`set_threads`'s,
    else one per usable core)."""
    if _threads is not None:
        return _threads
    env = os.environ.get("ARMSIM_THREADS", "")
    if env.isdigit() and int(env) > 0:
        return int(env)
    return max(1, len(os.sched_getaffinity(0)))


def map_blocks(fn, B: int, minimum: int = 64):
    """``fn(first, last)`` over contiguous blocks of range(B), in threads when B >= ``minimum``
    and more than one thread is allowed; returns the blocks' results in order. The pool lives
    only for the call (no thread survives it, so a later fork inherits none)."""
    threads = min(get_threads(), B // max(1, minimum // 2))
    if threads <= 1 or B < minimum:
        return [fn(0, B)]
    edges = np.linspace(0, B, threads + 1).astype(int)
    with ThreadPoolExecutor(threads) as pool:
        return list(pool.map(fn, edges[:-1], edges[1:]))
