"""A sweep's study: what it runs and what its folder holds.

* :class:`RunSpec`: one run (a scenario file, a seed, settings), identified by its content
  (:func:`identity`: the parsed scenario with every default explicit, the robot file's bytes,
  armsim's version);
* :func:`plan_sweep`: scenarios x settings x seeds, the same content once;
* ``--seeds`` and ``--set`` (values read as TOML; errors blamed on ``--set``);
* :class:`Definition`: the folder's manifest ``DIR/sweep.json`` (inputs with their SHA-256,
  seeds, settings), kept by :func:`settle_definition`: the same study resumes, another is
  refused unless extended.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planners.errors import ArmsimError, ScenarioError, SweepError


@dataclass(frozen=True)
class RunSpec:
    """One run: a scenario file (absolute path), a seed and settings overrides
    (``(("planner.particles", 20),)``), the sweep folder (absolute), and what it writes
    besides results. ``name`` and ``digest`` (:func:`identity`) make its :attr:`run_id`."""

    path: str
    seed: int
    settings: tuple[tuple[str, Any], ...]
    out: str
    render: bool = False
    plots: bool = True  # (not part of run_id: the figures do not change the results)
    name: str = ""
    digest: str = ""
    arrays: bool = False  # each path's trajectory.npz (~5-15 MB a run; not part of run_id)

    @property
    def run_id(self) -> str:
        return f"{self.name or Path(self.path).stem}__s{self.seed}__{self.digest[:12]}"


def identity(scenario) -> str:
    """The SHA-256 (hex) of what a run holds: the scenario as parsed with every default
    explicit, its robot file's bytes in place of its path, and armsim's version."""
    from planners.scenario import scenario_table
    from sim.metrics import armsim_version, file_sha256

    table = scenario_table(scenario)
    sha = file_sha256(scenario.robot_spec) if scenario.robot_spec else None
    if sha is not None:
        table["robot"] = {"file_sha256": sha}
    key = json.dumps({"scenario": table, "armsim": armsim_version()}, sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()


def parse_seeds(text: str) -> list[int]:
    """``0:4`` -> 0, 1, 2, 3 (half-open, as in Python); ``5``; ``1,3,7``."""
    try:
        if ":" in text:
            lo, hi = (int(x) for x in text.split(":"))
            if hi <= lo:
                raise ValueError
            return list(range(lo, hi))
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise ScenarioError(
            f"--seeds: expected START:STOP (half-open), N or a comma list, got {text!r}"
        ) from None


def _value(text: str, item: str):
    """A --set value read as TOML (numbers, booleans, strings in quotes, arrays, inline
    tables); a bare word is a string (``via=stop``)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        if text and all(c.isalnum() or c in "_-." for c in text):
            return text
        raise SweepError(f"--set {item}: {text!r} is not a TOML value") from None


def _split_values(text: str) -> list[str]:
    """``20,40`` -> [20, 40]; commas inside brackets, braces or quotes do not split
    (``[1.0,1.0],[2.0,2.0]`` is two arrays)."""
    parts, depth, quote, start = [], 0, "", 0
    for i, c in enumerate(text):
        if quote:
            quote = "" if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    return [p.strip() for p in parts + [text[start:]]]


def parse_settings(items: list[str]) -> list[tuple[tuple[str, Any], ...]]:
    """``["planner.particles=20,40", "via=stop"]`` -> the cross product of the values (each
    value TOML, so ``'limits.max_velocity=[1.0,1.0,1.0,1.0,1.0]'`` sets a list)."""
    axes, keys = [], set()
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not key or not values.strip():
            raise SweepError(f"--set: expected KEY=V1[,V2...], got {item!r}")
        if key in keys:
            raise SweepError(f"--set {key}: given twice; give its values in one --set")
        if key == "planner.seed":
            raise SweepError("--set planner.seed: the seeds are --seeds (START:STOP, N or a list)")
        keys.add(key)
        axes.append([(key, _value(v, item)) for v in _split_values(values)])
    return [tuple(combo) for combo in itertools.product(*axes)] if axes else [()]


def scenario_files(inputs: list[str]) -> list[Path]:
    """Scenario files from files and folders (every ``*.toml`` of a folder, sorted)."""
    out = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            out.extend(sorted(f.resolve() for f in p.glob("*.toml")))
        elif p.is_file():
            out.append(p.resolve())
        else:
            raise ScenarioError(f"{p}: no such scenario file or folder")
    if not out:
        raise ScenarioError(f"no scenario files in {inputs}")
    return out


def load_with(path: str, seed: int, settings) -> Any:
    """The scenario at ``path`` with the run's seed and settings applied (validated). An error
    the settings cause is blamed on ``--set``, one the file has without them on the file."""
    from copy import deepcopy

    from planners.scenario import scenario_from_dict
    from planners.toml_io import read_toml

    p = Path(path)
    data = read_toml(p, ScenarioError, "scenario")

    def validated(table: dict, not_a_table: Exception):
        if not isinstance(table.get("planner", {}), dict):
            raise not_a_table
        table.setdefault("planner", {})["seed"] = int(seed)
        return scenario_from_dict(table, source=str(p), base_dir=p.parent)

    # the file's own errors first, named as the file's
    planner = data.get("planner")
    alone = validated(deepcopy(data) if settings else data,
                      ScenarioError(f"{p}: planner: expected a table, got {planner!r}"))  # fmt: skip
    if not settings:
        return alone
    given = ", ".join(f"{k}={v!r}" for k, v in settings)
    for key, value in settings:
        table = data
        *parents, leaf = key.split(".")
        for part in parents:
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise SweepError(f"--set {key}: {part} is not a table in {p.name}")
        table[leaf] = value
    try:
        return validated(data, SweepError(f"--set {given}: planner must stay a table"))
    except SweepError:
        raise
    except ArmsimError as exc:
        why = str(exc).removeprefix(f"{p}: ")
        raise SweepError(f"--set {given}: {why}") from None


MANIFEST = "sweep.json"


@dataclass(frozen=True)
class Definition:
    """What a sweep folder studies (``DIR/sweep.json``): ``inputs`` ((absolute path, SHA-256)
    pairs), ``seeds``, ``settings`` (combinations, as lists of [key, value]); ``render`` and
    ``plots`` and ``arrays`` say what its runs write (widened, never narrowed, by a later
    command)."""

    inputs: tuple[tuple[str, str], ...]
    seeds: tuple[int, ...]
    settings: tuple[str, ...]  # each combination as canonical JSON
    render: bool = False
    plots: bool = True
    arrays: bool = False

    @staticmethod
    def of(files, seeds, settings, render: bool, plots: bool, arrays: bool = False) -> Definition:
        from sim.metrics import file_sha256

        inputs = tuple(sorted((str(f), file_sha256(str(f))) for f in files))
        combos = tuple(sorted(json.dumps([list(kv) for kv in c]) for c in settings))
        return Definition(inputs, tuple(sorted(set(seeds))), combos, render, plots, arrays)

    def differences(self, other: Definition) -> list[str]:
        """How ``other`` (this command's) differs from this one (the folder's), in words."""
        out = []
        mine, theirs = dict(self.inputs), dict(other.inputs)
        changed = [p for p in mine.keys() & theirs.keys() if mine[p] != theirs[p]]
        if changed:
            out.append(f"{'/'.join(Path(sorted(changed)[0]).parts[-2:])} changed since it was swept"
                       + (f" (and {len(changed) - 1} more)" if len(changed) > 1 else ""))  # fmt: skip
        for label, a, b in (("input", mine.keys() - theirs.keys(), theirs.keys() - mine.keys()),
                            ("seed", set(self.seeds) - set(other.seeds),
                             set(other.seeds) - set(self.seeds)),
                            ("setting", set(self.settings) - set(other.settings),
                             set(other.settings) - set(self.settings))):  # fmt: skip
            show = (lambda x: "/".join(Path(x).parts[-2:])) if label == "input" else str  # noqa: E731
            if b:
                out.append(f"{label}s new here: {', '.join(sorted(map(show, b)))[:120]}")
            if a:
                out.append(f"{label}s there, not here: {', '.join(sorted(map(show, a)))[:120]}")
        return out

    def widened(self, other: Definition) -> Definition:
        return Definition(
            tuple(sorted(set(self.inputs) | set(other.inputs))),
            tuple(sorted(set(self.seeds) | set(other.seeds))),
            tuple(sorted(set(self.settings) | set(other.settings))),
            self.render or other.render,
            self.plots or other.plots,
            self.arrays or other.arrays,
        )

    def write(self, out: Path) -> None:
        from sim.metrics import armsim_version

        text = json.dumps({"format": 1, "armsim": armsim_version(),
                           "inputs": [list(i) for i in self.inputs], "seeds": list(self.seeds),
                           "settings": [json.loads(c) for c in self.settings],
                           "render": self.render, "plots": self.plots,
                           "arrays": self.arrays}, indent=2)  # fmt: skip
        tmp = out / f".{MANIFEST}.tmp"
        tmp.write_text(text + "\n")
        tmp.replace(out / MANIFEST)

    @staticmethod
    def read(out: Path) -> Definition | None:
        path = out / MANIFEST
        if not path.exists():
            return None
        try:
            d = json.loads(path.read_text())
            return Definition(
                tuple(tuple(i) for i in d["inputs"]), tuple(d["seeds"]),
                tuple(sorted(json.dumps(c) for c in d["settings"])), bool(d["render"]),
                bool(d["plots"]), bool(d.get("arrays", True)),  # (before --arrays: always)
            )  # fmt: skip
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SweepError(f"{path}: not a sweep manifest ({exc}); nothing was changed") from None


def settle_definition(
    out: Path, definition: Definition, extend: bool, recorded: bool = False
) -> Definition:
    """The folder's study after this command: the same definition (or one within it)
    resumes, ``extend`` widens it; anything else raises SweepError naming the difference
    (``recorded``: the folder's database holds rows). Written before any run."""
    old = Definition.read(out)
    if old is None:
        if recorded and not extend:
            raise SweepError(
                f"{out}: holds results but no {MANIFEST} (a sweep of an older armsim): "
                "--extend adopts it as this study, or sweep into another folder"
            )
        definition.write(out)
        return definition
    inside = (set(definition.inputs) <= set(old.inputs) and set(definition.seeds) <= set(old.seeds)
              and set(definition.settings) <= set(old.settings))  # fmt: skip
    if not inside:  # (a command within the study resumes its part of it)
        if not extend:
            raise SweepError(
                f"{out} holds another study: {'; '.join(old.differences(definition))}. The "
                "same command resumes it; --extend widens it; or sweep into another folder"
            )
    new = old.widened(definition)
    if new != old:
        new.write(out)
    return new


def plan_sweep(inputs, seeds, settings, out, render=False, plots=True,
               arrays=False) -> list[RunSpec]:  # fmt: skip
    """Every run of scenarios x settings x seeds, each with its content identity
    (:func:`identity`); the same content twice (two folders, one file) is one run. A scenario
    file that cannot be read is one run of its own (recorded as its user error); a setting
    that does not fit raises SweepError before anything runs."""
    from sim.metrics import armsim_version

    out = str(Path(out).resolve())
    specs: dict[str, RunSpec] = {}
    for f in scenario_files(inputs):
        for combo in settings:
            try:
                base = load_with(str(f), seeds[0], combo)
            except SweepError:
                raise
            except ArmsimError:  # the file's own error: its run records it
                key = json.dumps([[list(kv) for kv in combo], armsim_version()]).encode()
                digest = hashlib.sha256(Path(f).read_bytes() + key).hexdigest()
                for s in seeds:
                    spec = RunSpec(str(f), s, combo, out, render, plots, Path(f).stem,
                                   hashlib.sha256(f"{digest}{s}".encode()).hexdigest(),
                                   arrays)  # fmt: skip
                    specs.setdefault(spec.run_id, spec)
                continue
            for s in seeds:
                sc = base.with_seed(s)
                spec = RunSpec(str(f), s, combo, out, render, plots, sc.name, identity(sc),
                               arrays)  # fmt: skip
                specs.setdefault(spec.run_id, spec)
    return list(specs.values())


