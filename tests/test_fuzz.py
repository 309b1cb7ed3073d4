"""Property: any random mutation of a valid scenario or robot file (``tests/fuzzing.py``) ends
``armsim run`` with exit 0, 2 or 3, never 1; an error is one line naming the file, and nothing
is written for it. (``bench/fuzz.py`` runs thousands of these.)"""

from __future__ import annotations

import numpy as np
from fuzzing import mutated_case, to_toml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planners.errors import ScenarioError
from planners.toml_io import parse_toml
from sim.app.cli import main


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 2**32 - 1))
def test_a_mutated_file_is_never_an_internal_error(tmp_path_factory, capsys, seed):
    folder = tmp_path_factory.mktemp("fuzz")
    path = mutated_case(np.random.default_rng(seed), folder)
    out = folder / "out"
    code = main(["run", str(path), "--out", str(out), "--no-render", "--no-plots", "--quiet"])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code in (0, 2, 3), err
    assert "Traceback" not in err
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("armsim: error: "), err
        assert str(folder) in lines[0] or "robot" in lines[0], err  # it names the file
        assert not out.exists()
    else:
        assert (out / "metrics.json").is_file()
        assert all(line.startswith(("armsim: note:", "armsim: fault:")) for line in lines), err
    assert not [p.name for p in folder.iterdir() if p.name.startswith(".")]


@given(st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**63 - 1)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(min_size=1, max_size=5), kids, max_size=4),
    max_leaves=20,
).filter(lambda v: isinstance(v, dict)))
def test_the_fuzzers_writer_keeps_what_a_tree_means(tree):
    """The mutated files mean what the mutation made (else the property above tests less)."""
    tree = _no_none(tree)
    back = parse_toml(to_toml(tree), "t.toml", ScenarioError)
    assert _same(back, tree)


def _no_none(v):
    if isinstance(v, dict):
        return {k: _no_none(x) for k, x in v.items() if x is not None}
    if isinstance(v, list):
        return [_no_none(x) for x in v if x is not None]
    return v


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (np.isnan(a) and np.isnan(b)) or a == b
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b
