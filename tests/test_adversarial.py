"""Hostile and careless inputs, end to end through ``armsim run``: the corpus in
``tests/adversarial/`` (each file's first line ``# expect: CODE [text]`` says the exit code and
a text its stderr must hold), files too large to keep in the repository (written here),
outputs that cannot be written, and folders finished into place by racing ``--force`` runs.

Every case holds the same rules: exit 2 for a user error, 0 for a scenario that is odd but
fine, never 1; one line on stderr for an error (``armsim: error: ...``), only ``armsim:
note:`` lines otherwise; nothing written where there is an error, nothing temporary left."""

from __future__ import annotations

import multiprocessing
import subprocess
import sys
from pathlib import Path

import pytest

from sim.app.cli import main

CORPUS = Path(__file__).parent / "adversarial"
FILES = sorted(CORPUS.glob("*.toml"))


def _expectation(path: Path) -> tuple[int, str]:
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect: "), f"{path.name}: no '# expect:' line"
    code, _, text = first[len("# expect: ") :].partition(" ")
    return int(code), text.strip()


def _check(code: int, expected: int, text: str, stderr: str, renders: Path) -> None:
    lines = stderr.strip().splitlines()
    assert code == expected, stderr
    assert "Traceback" not in stderr
    if expected == 2:
        assert len(lines) == 1 and lines[0].startswith("armsim: error: "), stderr
        assert len(lines[0]) <= 400
        assert not renders.exists() or not any(renders.iterdir()), "written despite the error"
    else:
        assert all(line.startswith("armsim: note: ") for line in lines), stderr
        runs = list(renders.iterdir())
        assert runs and all((run / "metrics.json").is_file() for run in runs)
        assert not [p.name for p in renders.iterdir() if p.name.startswith(".")]
    assert text in stderr


def test_the_corpus_holds_a_file_per_class():
    assert len(FILES) >= 30
    codes = [_expectation(f)[0] for f in FILES]
    assert codes.count(0) >= 5 and codes.count(2) >= 25


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_corpus_file(path, tmp_path, monkeypatch, capsys):
    expected, text = _expectation(path)
    monkeypatch.chdir(tmp_path)  # the default output folder: renders/<name> here
    code = main(["run", str(path), "--no-render", "--quiet"])
    _check(code, expected, text, capsys.readouterr().err, tmp_path / "renders")


def _fresh(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sim", *args], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300)  # fmt: skip


INT64 = "64-bit range [-9223372036854775808, 9223372036854775807]"
HEAD = 'name = "big"\nrobot = "vx300"\ninterpolation = "joint"\n'
TAIL = "\n[[waypoints]]\nposition = [0.35, 0.2, 0.2]\n"


@pytest.mark.parametrize(
    "body, text",
    [
        # tables and arrays nested 20,000 deep (tomllib recurses per level)
        ("[[waypoints]]\nposition = " + "[" * 20000 + "]" * 20000 + "\n", "not valid TOML"),
        # an integer of 5,000 digits (Python refuses to convert more than 4,300)
        ("[[waypoints]]\nposition = [" + "7" * 5000 + ", 0.0, 0.2]\n", f"{INT64} (at line 5)"),
        # 1.4 million numbers and one string: 10 MB, more than any scenario needs
        ("[[waypoints]]\nposition = [" + "0.125, " * 1_400_000 + '"x"]\n', "larger than any"),
        # 300,000 numbers and one string: the message quotes the value short
        ("[[waypoints]]\nposition = [" + "0.125, " * 300_000 + '"x"]\n', "expected a list"),
    ],
    ids=["nested-20000", "int-5000-digits", "10-MB", "long-value"],
)
def test_files_too_large_for_the_corpus(tmp_path, body, text):
    path = tmp_path / "big.toml"
    path.write_text(HEAD + body + TAIL)
    res = _fresh(tmp_path, "run", str(path), "--no-render")
    _check(res.returncode, 2, text, res.stderr, tmp_path / "renders")


def _read_only_place(tmp_path: Path) -> Path:
    """A folder this process cannot create folders in (root ignores mode bits: then a
    read-only kernel filesystem)."""
    ro = tmp_path / "read-only"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        (ro / "probe").mkdir()
    except OSError:
        return ro
    (ro / "probe").rmdir()
    for place in (Path("/sys/kernel"), Path("/proc")):
        try:
            (place / "armsim-probe").mkdir()
        except OSError:
            return place
    pytest.skip("no read-only folder here")


def test_an_unwritable_output_folder_is_found_before_any_work(tmp_path, capsys):
    place = _read_only_place(tmp_path)
    scenario = CORPUS / "repeated_waypoint_joint.toml"
    for out in (place / "run", place / "deeper" / "run"):
        code = main(["run", str(scenario), "--out", str(out), "--no-render", "--quiet"])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1, err
        assert f"output folder {out}: cannot write into {place}" in err
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    code = main(["run", str(scenario), "--out", str(blocked / "run"), "--no-render"])
    assert code == 2 and f"{blocked} is not a folder" in capsys.readouterr().err
    # the folder is checked before planning: no planning time was spent (no plan's output)
    assert not (tmp_path / "renders").exists()


def test_a_name_the_filesystem_cannot_hold_is_refused_up_front(tmp_path, capsys):
    from sim.app import output

    long = tmp_path / ("n" * 240)  # fits NAME_MAX (255), but not with the temporary suffix
    with pytest.raises(output.OutputError, match="leaves no room for the temporary folder"):
        output.check_writable(long)
    output.check_writable(tmp_path / ("n" * 200))


def test_the_writability_probe_is_removed_when_a_signal_lands_right_after_it_is_made(tmp_path, monkeypatch):
    """A Ctrl-C between making the probe folder and removing it had left it behind (the fifty
    signals test found one): the exception now unwinds through its removal."""
    import os

    from sim.app import output

    made = os.mkdir

    def mkdir_then_interrupted(path, *args):
        made(path, *args)
        raise KeyboardInterrupt

    monkeypatch.setattr(output.os, "mkdir", mkdir_then_interrupted)
    with pytest.raises(KeyboardInterrupt):
        output.check_writable(tmp_path / "run")
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []
    output.check_writable(tmp_path / "run")
    assert list(tmp_path.iterdir()) == []


def _race(out: str, rounds: int, tag: int, barrier) -> int:
    from sim.app import output

    out_path = Path(out)
    barrier.wait()
    for k in range(rounds):
        tmp = output.staging(out_path)
        (tmp / "who").write_text(f"{tag} {k}")
        (tmp / "metrics.json").write_text("{}")
        output.move_into_place(tmp, out_path, force=True)
    return tag


def test_racing_force_runs_leave_one_whole_folder(tmp_path):
    """Four processes finish 150 folders each into one place with --force: none fails, the
    folder seen at the end is one of them whole, nothing temporary is left beside it."""
    out = tmp_path / "run"
    ctx = multiprocessing.get_context("spawn")
    barrier = ctx.Manager().Barrier(4)
    with ctx.Pool(4) as pool:
        tags = pool.starmap(_race, [(str(out), 150, t, barrier) for t in range(4)])
    assert sorted(tags) == [0, 1, 2, 3]
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "who"]
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_leftovers_of_a_dead_process_are_removed_and_a_live_ones_kept(tmp_path):
    from sim.app import output

    out = tmp_path / "run"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()  # fmt: skip
    (tmp_path / f".run.armsim-{dead}-abcdefgh").mkdir()
    mine = output.staging(out)
    output.remove_leftovers(out)
    assert [p.name for p in tmp_path.iterdir()] == [mine.name]


def test_five_hundred_obstacles_run_quietly(tmp_path, monkeypatch, capsys):
    """500 obstacles around the arm, out of its way: planned, simulated and plotted with no
    warning from any library (matplotlib warned about the 3-D figure's 500 surfaces)."""
    import numpy as np

    rng = np.random.default_rng(500)
    text = (CORPUS / "repeated_waypoint_joint.toml").read_text()
    for k in range(500):
        a, r, z = rng.uniform(0, 2 * np.pi), rng.uniform(1.0, 2.5), rng.uniform(0.05, 0.8)
        shape, size = [("sphere", "[0.03]"), ("box", "[0.02, 0.03, 0.04]"),
                       ("cylinder", "[0.02, 0.05]")][k % 3]  # fmt: skip
        text += (f'\n[[obstacles]]\nshape = "{shape}"\nposition = [{r * np.cos(a):.4f}, '
                 f"{r * np.sin(a):.4f}, {z:.4f}]\nsize = {size}\n")  # fmt: skip
    path = tmp_path / "many.toml"
    path.write_text(text)
    monkeypatch.chdir(tmp_path)
    code = main(["run", str(path), "--no-render", "--quiet"])
    err = capsys.readouterr().err
    assert code == 0 and err == "", err
    assert (tmp_path / "renders" / "rep" / "paths_3d.png").is_file()
