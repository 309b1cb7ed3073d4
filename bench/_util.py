"""Small helpers shared by the benchmark scripts (timing, machine description)."""

from __future__ import annotations

import os
import platform
import time

import numpy as np


def best_of(fn, repeat: int = 5, number: int = 1) -> float:
    """Best wall time [s] of ``number`` calls, over ``repeat`` rounds, per call."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


def machine() -> str:
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"


def header(title: str) -> None:
    print(f"# {title}")
    print(f"# {machine()}")
    print()
