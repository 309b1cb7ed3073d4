"""A Python entry to a kernel compiled for other kernels only (``kernel(entry=False)``, which
raises TypeError when called from Python): ``entry(kworld.scratch)(world, n)`` calls it
through a compiled caller of the same parameters, made once per kernel and not cached."""

from __future__ import annotations

import functools
import inspect

import numba


@functools.cache
def entry(callee):
    """A compiled function that takes ``callee``'s parameters (its defaults too) and returns
    what ``callee`` returns."""
    params = ", ".join(inspect.signature(callee.py_func).parameters)
    namespace = {"callee": callee}
    exec(f"def call({params}):\n    return callee({params})\n", namespace)
    call = namespace["call"]
    call.__defaults__ = callee.py_func.__defaults__
    call.__qualname__ = f"entry_{callee.py_func.__name__}"
    return numba.njit(call)
