"""Validation of parsed TOML tables (robot and scenario files): one checker whose every error
names the file, the key and what is allowed, as ``<source>: <key>: <what is wrong>``."""

from __future__ import annotations

import math
import reprlib
from typing import Any, Callable

import numpy as np

QUOTE_CHARS = 80  # the most of a value an error message quotes
_REPR = reprlib.Repr()
_REPR.maxlist = _REPR.maxdict = 8
_REPR.maxstring = _REPR.maxother = QUOTE_CHARS
_REPR.maxlevel = 3


def shorten(text: str, limit: int = 200) -> str:
    """``text`` (a path, a name) itself if at most ``limit`` characters, else its start and
    end around '...'."""
    text = str(text)
    if len(text) <= limit:
        return text
    half = (limit - 3) // 2
    return text[:half] + "..." + text[-half:]


def quote(value: Any, limit: int = QUOTE_CHARS) -> str:
    """``repr(value)`` cut to about ``limit`` characters: a message names a bad value without
    repeating a 10 MB list (reprlib keeps the first items of each level, then '...')."""
    if isinstance(value, np.ndarray):
        value = value.tolist() if value.size <= 64 else value.ravel()[:8].tolist() + ["..."]
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class TableChecker:
    """Checks values read from ``source``, raising ``error(message)`` (the caller's exception
    type, e.g. ScenarioError or RobotFileError)."""

    def __init__(self, source: str, error: Callable[[str], Exception]):
        self.source = source
        self.error = error

    def fail(self, key: str, msg: str) -> Exception:
        """The error for ``key`` (empty: the file's top level)."""
        return self.error(f"{self.source}: {key}: {msg}" if key else f"{self.source}: {msg}")

    def keys(
        self, table: Any, key: str, allowed: set[str], required: set[str] = frozenset()
    ) -> dict:
        """``table`` is a table whose keys are among ``allowed`` and include ``required``."""
        if not isinstance(table, dict):
            raise self.fail(key, f"expected a table, got {type(table).__name__}")
        unknown = sorted(set(table) - set(allowed))
        if unknown:
            raise self.fail(key, f"unknown keys {unknown}; allowed: {sorted(allowed)}")
        missing = sorted(set(required) - set(table))
        if missing:
            raise self.fail(key, f"missing required keys {missing}")
        return table

    def numbers(self, value: Any, key: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
        """Finite numbers (booleans and strings refused): a flat list of any length with
        ``shape`` None, else exactly ``shape`` (``()`` a single number; ``(rows, cols)`` a list
        of rows, each checked for its length)."""
        if shape is not None and len(shape) == 2 and isinstance(value, list):
            for i, row in enumerate(value):
                if not isinstance(row, list) or len(row) != shape[1]:
                    got = len(row) if isinstance(row, list) else quote(row)
                    raise self.fail(f"{key}[{i}]", f"a row takes {shape[1]} values, got {got}")
            flat = [x for row in value for x in row]
        elif shape == ():
            flat = [value]
        else:
            flat = value if isinstance(value, list) else [[]]  # (not a list: refused below)
        if not all(map(_is_number, flat)):
            want = "a list of numbers" if shape is None else f"numbers of shape {shape}"
            raise self.fail(key, f"expected {want}, got {quote(value)}")
        arr = np.array(value, dtype=float)
        if shape is not None and arr.shape != shape:
            raise self.fail(key, f"expected shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise self.fail(key, f"every value must be finite, got {quote(value)}")
        return arr

    def vector(self, value: Any, key: str, size: int | None = None) -> np.ndarray:
        """A flat list of finite numbers, of ``size`` values if given."""
        arr = self.numbers(value, key)
        if size is not None and arr.size != size:
            raise self.fail(key, f"expected {size} values, got {arr.size}")
        return arr

    def within(
        self, arr: np.ndarray, key: str, lo: float, hi: float, lo_open: bool = False
    ) -> np.ndarray:
        """``arr`` with every value in [lo, hi] (``lo_open``: (lo, hi]): physical ranges, named
        in the message with the first value outside (the values quoted short)."""
        arr = np.asarray(arr, dtype=float)
        bad = (arr <= lo if lo_open else arr < lo) | (arr > hi)
        if np.any(bad):
            where = tuple(int(i) for i in np.argwhere(bad)[0])
            at = key + "".join(f"[{i}]" for i in where) if arr.ndim else key
            rng = f"({lo:g}, {hi:g}]" if lo_open else f"[{lo:g}, {hi:g}]"
            raise self.fail(at, f"{float(arr[where]):.6g} is outside the range {rng}")
        return arr

    def number(self, value: Any, key: str, lo: float, hi: float = math.inf, integer: bool = False):
        """One number (an integer with ``integer``) in [lo, hi]."""
        ok_type = isinstance(value, int) if integer else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok_type or not (lo <= value <= hi):
            kind = "an integer" if integer else "a number"
            rng = f">= {lo}" if hi == math.inf else f"in [{lo}, {hi}]"
            raise self.fail(key, f"expected {kind} {rng}, got {quote(value)}")
        return value
