"""Reading the project's TOML input files (robots, scenarios) with errors that name the file.

Parsing is guarded the way the data will be used: TOML's integers are 64-bit (the spec asks a
reader to refuse the rest; tomllib turns a 400-digit integer into a Python int that no float
holds, and one of 5,000 digits into a ValueError), and no project file nests tables or arrays
more than a few levels (tomllib recurses once per level: 20,000 nested brackets are a
RecursionError)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from planners.errors import ArmsimError

INT_MIN, INT_MAX = -(2**63), 2**63 - 1  # TOML's integer range
MAX_DEPTH = 16  # tables and arrays nested; the project's files use at most 4
# The largest input file read: 50,000 obstacles or waypoints fit in 4 MiB, and tomllib takes
# ~0.4 s per MiB here (a 10 MB file of numbers: 4 s before any check).
MAX_BYTES = 4 * 2**20


def parse_toml(text: str, source: str, error: type[ArmsimError]) -> dict:
    """Parse ``text`` (read from ``source``); bad syntax, an integer beyond 64 bits or nesting
    deeper than :data:`MAX_DEPTH` raises ``error`` naming the source (and the key)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from None
    except ValueError:  # int(): more digits than Python converts
        found = re.search(r"\d{4000,}", text)
        line = f" (at line {text.count(chr(10), 0, found.start()) + 1})" if found else ""
        raise error(
            f"{source}: not valid TOML: an integer beyond TOML's 64-bit range "
            f"[{INT_MIN}, {INT_MAX}]{line}"
        ) from None
    except RecursionError:
        raise error(f"{source}: not valid TOML: nested deeper than {MAX_DEPTH} levels") from None
    _check_tree(data, source, error)
    return data


def _check_tree(data: dict, source: str, error: type[ArmsimError]) -> None:
    """Walk the parsed tree without recursion: every integer within 64 bits, nesting bounded."""
    stack: list[tuple[str, object, int]] = [("", data, 0)]
    while stack:
        key, value, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise error(f"{source}: {key}: nested deeper than {MAX_DEPTH} levels")
        if isinstance(value, dict):
            stack.extend(
                (f"{key}.{k}" if key else str(k), v, depth + 1) for k, v in value.items()
            )
        elif isinstance(value, list):
            stack.extend((f"{key}[{i}]", v, depth + 1) for i, v in enumerate(value))
        elif isinstance(value, int) and not isinstance(value, bool):
            if not INT_MIN <= value <= INT_MAX:
                digits = len(str(abs(value))) if abs(value) < 10**4000 else "thousands of"
                raise error(
                    f"{source}: {key}: an integer of {digits} digits is beyond TOML's 64-bit "
                    f"range [{INT_MIN}, {INT_MAX}]"
                )


def read_toml(path: Path, error: type[ArmsimError], kind: str) -> dict:
    """Parse ``path``; a missing file or bad syntax raises ``error`` naming the file."""
    if not path.is_file():
        raise error(f"{path}: no such {kind} file")
    size = path.stat().st_size
    if size > MAX_BYTES:
        raise error(
            f"{path}: {size / 2**20:.1f} MiB is larger than any {kind} file needs "
            f"(at most {MAX_BYTES // 2**20} MiB)"
        )
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read the {kind} file: {exc}") from None
    return parse_toml(text, str(path), error)


def to_toml(table: dict) -> str:
    """TOML text of a scenario table as :func:`planners.generate.generate_scenario` and
    :func:`planners.scenario.scenario_table` make it (floats in full round-trip precision)."""

    def value(v) -> str:
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        return "[" + ", ".join(value(x) for x in v) + "]"

    lines = [f"{k} = {value(v)}" for k, v in table.items() if not isinstance(v, (dict, list))]
    lines += [
        f"{k} = {value(v)}"
        for k, v in table.items()
        if isinstance(v, list) and v and not isinstance(v[0], dict)
    ]
    for key in ("waypoints", "obstacles"):
        for item in table.get(key, []):
            lines += ["", f"[[{key}]]"] + [f"{k} = {value(v)}" for k, v in item.items()]
    for key, sub in table.items():
        if isinstance(sub, dict):
            lines += ["", f"[{key}]"] + [f"{k} = {value(v)}" for k, v in sub.items()]
    return "\n".join(lines) + "\n"
