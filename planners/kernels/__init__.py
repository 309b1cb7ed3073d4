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
``polyline``       the via-point search's fitness of joint polylines, NumPy's sums to the bit
``topp``           the time-optimal law's reachability analysis (TOPP-RA)
``laws``           time laws s(t) evaluated: the optimal law, quintics in its time or a path's
``ratio``          the limit ratio of a path's samples under a time law (the chain rule)
``spline``         the cubic spline's tridiagonal system (as LAPACK's ``dgtsv``) and evaluation
``compiling``      how a kernel is compiled and cached (:func:`kernel`)
``libraries``      numba's code libraries, patched: only the code that runs is built; fast loads
=================  ===========================================================================

Arrays travel into compiled code as small NamedTuples (``Chain``, ``World``) instead of long
positional lists. Inside hot loops entries are read one by one, never through slices: a slice
of an array costs a reference-count round trip (two atomic operations), and with them the
world query took twice as long (105 against 50 ms for 20,000 Puma configurations, exact
distances). Shared callees are never handed literal constants (numba types a literal ``0`` or
``True`` apart from an ``int64`` or ``bool`` and compiles the callee again). The same round
trip came with every call between kernels, for every array passed or read from a NamedTuple:
callees that allocate nothing are compiled without reference counting
(``kernel(refcounts=False)``).
Conventions: transforms are 4x4 row-major. Every kernel is a :func:`kernel`
(:mod:`planners.kernels.compiling`): compiled code is cached on disk, so only the first run on
a machine compiles it, once across the processes that start together, and a cached kernel
loads in milliseconds.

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

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from planners.kernels.compiling import KERNELS_DIR, kernel

__all__ = ["KERNELS_DIR", "as_input", "get_threads", "kernel", "map_blocks", "set_threads"]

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
    if B < minimum:
        return [fn(0, B)]
    threads = min(get_threads(), B // max(1, minimum // 2))
    if threads <= 1:
        return [fn(0, B)]
    edges = np.linspace(0, B, threads + 1).astype(int)
    with ThreadPoolExecutor(threads) as pool:
        return list(pool.map(fn, edges[:-1], edges[1:]))
