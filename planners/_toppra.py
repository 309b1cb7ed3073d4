"""toppra (Pham & Pham 2018's TOPP-RA), imported once and without matplotlib.pyplot: the
reference solver of the time-optimal law (:mod:`planners.timing`'s ``solver="toppra"``, which
the tests and benchmarks compare the compiled one with) and its constraint classes
(:mod:`planners.limits`)."""

from __future__ import annotations

import importlib
import logging
import sys
import types


def toppra():
    """toppra, imported once. Its ``toppra.parametrizer`` imports matplotlib.pyplot at import
    time, for plotting helpers armsim never calls (0.65 s of a fresh process's first plan,
    matplotlib's own package 0.15 s of it): where they are not loaded yet, toppra gets
    stand-ins that import the real module on first use, and the stand-ins are taken out of
    ``sys.modules`` again, so that everyone else imports the real ones. (The standard
    library's LazyLoader does not serve: the import statement itself reads the module's
    ``__spec__``, which loads it.)"""
    if "toppra" in sys.modules:
        return sys.modules["toppra"]
    stand_ins = {}
    for name in ("matplotlib", "matplotlib.pyplot"):
        if name not in sys.modules:
            stand_in = types.ModuleType(name)

            def __getattr__(attr, name=name):  # the real module, on first use
                for loaded in stand_ins:
                    if sys.modules.get(loaded) is stand_ins[loaded]:
                        del sys.modules[loaded]
                return getattr(importlib.import_module(name), attr)

            stand_in.__getattr__ = __getattr__
            stand_in.__path__ = []  # a package, so that its submodule can be imported
            stand_ins[name] = sys.modules[name] = stand_in
    if "matplotlib" in stand_ins and "matplotlib.pyplot" in stand_ins:
        stand_ins["matplotlib"].pyplot = stand_ins["matplotlib.pyplot"]
    try:
        import toppra
        import toppra.algorithm
        import toppra.constraint
    finally:
        for name, stand_in in stand_ins.items():
            if sys.modules.get(name) is stand_in:
                del sys.modules[name]
    # toppra's log is off: its "forward pass fails ... x[i] slightly reduced" warnings (420
    # lines for a path of rests) are retries it recovers from, and every law it returns is
    # checked densely against the limits by planners.timing, whose failures are our errors.
    logging.getLogger("toppra").setLevel(logging.CRITICAL + 1)
    return toppra
