"""Random mutations of valid scenario and robot files, for the property test
(``tests/test_fuzz.py``) and the fuzzing run (``bench/fuzz.py``): what a careless edit or a
hostile file does to a file that worked.

A mutation either edits the parsed tree (a value replaced by a hostile one, a key deleted or
added, a list emptied, shortened, lengthened or nested, a table turned into a value) and
writes it back as TOML, or edits the text itself (a line dropped or repeated, the file cut
short, ``[[`` turned into ``[``). Every draw comes from the numpy Generator passed in."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

CORPUS = Path(__file__).parent / "adversarial"
# Valid files to start from: small and quick to run whole (joint and Cartesian, two arms and a
# robot file of our own).
SEEDS = [
    CORPUS / "repeated_waypoint_joint.toml",
    CORPUS / "repeated_waypoint_cartesian.toml",
    CORPUS / "two_joint_arm.toml",
    CORPUS / "one_joint_arm.toml",
]

HOSTILE: list[Any] = [
    0, -1, 1, 2, 7, 0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, 2**62, -(2**63), 0.5, 3.0,
    1e-9, 1e9, math.nan, math.inf, -math.inf, "", "x", "ロボット", "sphere", "box", "joint",
    "cartesian", "time_optimal", "actuator", "a" * 1000, True, False, [], [[]], [1, 2],
    [0.1, 0.2, 0.3], [1e300, 0, 0], [[0.1, 0.2, 0.3]], {}, {"a": 1}, {"position": [0, 0, 0]},
    list(np.linspace(-1, 1, 50)),
]  # fmt: skip


def to_toml(table: dict) -> str:
    """Any parsed TOML tree as TOML text, every nested table and array inline (what the
    tree means is kept exactly: floats by repr, nan and inf by name)."""

    def string(text: str) -> str:  # JSON's escapes are TOML's, but for DEL
        return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")

    def key(k: str) -> str:
        bare = k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k)
        return k if bare else string(k)

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            if math.isnan(v):
                return "nan"
            if math.isinf(v):
                return "inf" if v > 0 else "-inf"
            return repr(v)
        if isinstance(v, str):
            return string(v)
        if isinstance(v, dict):
            return "{" + ", ".join(f"{key(k)} = {value(x)}" for k, x in v.items()) + "}"
        return "[" + ", ".join(value(x) for x in v) + "]"

    return "".join(f"{key(k)} = {value(v)}\n" for k, v in table.items())


def _nodes(tree: Any, path: tuple = ()) -> list[tuple]:
    """Every node's path (keys and indices) in the tree, the root excluded."""
    out = []
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) if isinstance(tree, list) else []
    for k, v in items:
        out.append((*path, k))
        out += _nodes(v, (*path, k))
    return out


def _parent(tree: Any, path: tuple) -> Any:
    for k in path[:-1]:
        tree = tree[k]
    return tree


def _hostile(rng: np.random.Generator, old: Any) -> Any:
    if isinstance(old, (int, float)) and not isinstance(old, bool) and rng.random() < 0.4:
        factor = rng.choice([0.0, -1.0, 1e-6, 1e6, 1.0 + 1e-12, 10.0, 0.1])
        return type(old)(old * factor) if isinstance(old, float) else int(old * factor)
    return HOSTILE[rng.integers(len(HOSTILE))]


def mutate_tree(tree: dict, rng: np.random.Generator) -> dict:
    """One random edit of a parsed tree (in place; returned)."""
    nodes = _nodes(tree)
    if not nodes:
        return tree
    path = nodes[rng.integers(len(nodes))]
    parent, k = _parent(tree, path), path[-1]
    old = parent[k]
    op = rng.choice(["replace", "replace", "replace", "delete", "add", "list", "wrap"])
    if op == "delete":
        del parent[k]
    elif op == "add" and isinstance(parent, dict):
        parent[rng.choice(["extra", "Position", "size ", "planner", "rpy", "euler"])] = _hostile(
            rng, old
        )
    elif op == "list" and isinstance(old, list):
        kind = rng.integers(4)
        if kind == 0:
            old.clear()
        elif kind == 1 and old:
            old.pop(int(rng.integers(len(old))))
        elif kind == 2 and old:
            old.append(old[int(rng.integers(len(old)))])
        else:
            old.append(_hostile(rng, old[0] if old else 0))
    elif op == "wrap":
        parent[k] = [old]
    else:
        parent[k] = _hostile(rng, old)
    return tree


def mutate_text(text: str, rng: np.random.Generator) -> str:
    """One random edit of the text itself."""
    lines = text.splitlines()
    op = rng.integers(4)
    if op == 0 and lines:
        del lines[int(rng.integers(len(lines)))]
    elif op == 1 and lines:
        i = int(rng.integers(len(lines)))
        lines.insert(i, lines[i])
    elif op == 2:
        return text[: int(rng.integers(len(text) + 1))]
    else:
        text = text.replace("[[", "[", 1) if "[[" in text else text + "\n[[waypoints]]\n"
        return text
    return "\n".join(lines) + "\n"


def mutate(text: str, rng: np.random.Generator, edits: int = 2) -> str:
    """``text`` (a valid file) after ``edits`` random edits (tree or text)."""
    for _ in range(edits):
        if rng.random() < 0.2:
            text = mutate_text(text, rng)
            continue
        try:
            tree = tomllib.loads(text)
        except tomllib.TOMLDecodeError:  # an earlier text edit broke it: edit the text again
            text = mutate_text(text, rng)
            continue
        text = to_toml(mutate_tree(tree, rng))
    return text


def mutated_case(rng: np.random.Generator, folder: Path) -> Path:
    """A mutated copy of one of :data:`SEEDS` written into ``folder`` (with its robot file,
    mutated too one time in three) -> the scenario's path."""
    seed = SEEDS[int(rng.integers(len(SEEDS)))]
    folder.mkdir(parents=True, exist_ok=True)
    text = seed.read_text()
    robot = tomllib.loads(text)["robot"]
    if robot.endswith(".toml"):
        robot_text = (seed.parent / robot).read_text()
        if rng.random() < 1 / 3:
            robot_text = mutate(robot_text, rng, edits=int(rng.integers(1, 3)))
        (folder / "robots").mkdir(exist_ok=True)
        (folder / robot).write_text(robot_text)
    path = folder / "scenario.toml"
    path.write_text(mutate(text, rng, edits=int(rng.choice([1, 1, 2]))))
    return path
