"""Reading the project's TOML input files (robots, scenarios) with errors that name the file."""

from __future__ import annotations

import tomllib
from pathlib import Path

from planners.errors import ArmsimError


def read_toml(path: Path, error: type[ArmsimError], kind: str) -> dict:
    """Parse ``path``; a missing file or bad syntax raises ``error`` naming the file."""
    if not path.is_file():
        raise error(f"{path}: no such {kind} file")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
