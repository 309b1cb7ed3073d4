"""Golden checks of the demo scenarios: what must not change, in bands that hold across CPUs.

* exactly: discrete facts (via points per segment, which segments were re-planned, the first
  contact's link and obstacle, verdicts and their fault kinds, the number of notes);
* within ``REL`` (2 %): the shortest path's durations and lengths (deterministic geometry and
  timing: a timing rule 5 % off fails here); within ``SEARCH_REL`` (25 %): the avoiding path's,
  which the PSO finds; within ``CONTACT_REL`` (15 %): contact counts and steps; within 0.02 s:
  the first contact's time; the paper's overheads within ``OVERHEAD_REL``;
* on every machine: invariants (clean avoiding path, planned peaks within the limits, every
  margin kept, the avoiding path no shorter than the shortest).

Bit-identity is a same-machine property (``test_paths.test_deterministic``): the PSO amplifies
last-bit differences of another BLAS kernel into other via points. Measured on the demos under
OpenBLAS's SkylakeX (default here), Haswell and Prescott kernels: the shortest paths agree to
1e-9, the avoiding paths' via counts and re-planned segments exactly, their segment durations
within 18 % (Puma segment 1: 1.718 s on one kernel, 1.416 s on the other two: another local
optimum of the same search), the length overhead within 1.5 % and the time overhead within 6 %.

Update on purpose with ``python tests/test_golden.py --update`` and say why in the commit.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

GOLDEN = Path(__file__).resolve().parent / "golden"
DEMOS = ["puma_shelf", "vx300_table"]
PATHS = ("shortest", "avoiding")
REL = 0.02
SEARCH_REL = 0.25
OVERHEAD_REL = {"path_length_ratio": 0.03, "time_ratio": 0.10}
CONTACT_REL = 0.15


def golden_subset(metrics: dict) -> dict:
    out = {"exact": {}, "relative": {}, "contacts": {}}
    for name in PATHS:
        p = metrics["paths"][name]
        c = p["contacts"]["robot_obstacle"]
        out["exact"][name] = {
            "via_points": [len(v) for v in p["via_points"]],
            "replanned_segments": [k for k, v in enumerate(p["via_points"]) if len(v)],
            "first_contact_link": c["first_link"],
            "first_contact_obstacle": c["first_obstacle"],
            "clean": p["verdict"]["clean"],
            "fault_kinds": sorted(f["kind"] for f in p["verdict"]["faults"]),
            "notes": len(p["notes"]),
        }
        out["relative"][name] = {
            "segment_durations_s": p["segment_durations_s"],
            "total_time_s": p["total_time_s"],
            "ee_path_length_m": p["ee_path_length_m"]["planned"],
            "tracked_path_length_m": p["ee_path_length_m"]["tracked"],
        }
        out["contacts"][name] = {
            kind: {
                "count": p["contacts"][kind]["count"],
                "steps": p["contacts"][kind]["steps"],
                "first_time_s": p["contacts"][kind]["first_time"],
            }
            for kind in ("robot_obstacle", "robot_floor", "robot_self")
        }
    out["relative"]["overheads"] = dict(metrics["overheads"])
    return out


def _metrics(demo_sims, name):
    from sim.metrics import scenario_metrics

    scenario, result, model, sims = demo_sims[name]
    return scenario_metrics(result, sims, None, {})


def _compare(actual: dict, expected: dict) -> list[str]:
    """Every difference beyond the bands, as lines (empty: passes)."""
    problems = []
    for name, facts in expected["exact"].items():
        for key, value in facts.items():
            if actual["exact"][name][key] != value:
                problems.append(f"{name}.{key}: {actual['exact'][name][key]} != {value}")

    def rel(a, e, key, band):
        a, e = np.asarray(a, float), np.asarray(e, float)
        if a.shape != e.shape or not np.allclose(a, e, rtol=band, atol=1e-9):
            problems.append(f"{key}: {a.tolist()} not within {band:.0%} of {e.tolist()}")

    for group, values in expected["relative"].items():
        for key, value in values.items():
            band = {"shortest": REL, "avoiding": SEARCH_REL}.get(group) or OVERHEAD_REL[key]
            rel(actual["relative"][group][key], value, f"{group}.{key}", band)
    for name, kinds in expected["contacts"].items():
        for kind, c in kinds.items():
            a = actual["contacts"][name][kind]
            for key in ("count", "steps"):
                if abs(a[key] - c[key]) > max(2, CONTACT_REL * c[key]):
                    problems.append(f"{name}.{kind}.{key}: {a[key]} vs {c[key]}")
            if (a["first_time_s"] is None) != (c["first_time_s"] is None) or (
                c["first_time_s"] is not None and abs(a["first_time_s"] - c["first_time_s"]) > 0.02
            ):
                problems.append(
                    f"{name}.{kind}.first_time_s: {a['first_time_s']} vs {c['first_time_s']}"
                )
    return problems


@pytest.mark.parametrize("name", DEMOS)
def test_demo_metrics_within_golden_bands(demo_sims, name):
    expected = json.loads((GOLDEN / f"{name}.json").read_text())
    problems = _compare(golden_subset(_metrics(demo_sims, name)), expected)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("name", DEMOS)
def test_demo_invariants(demo_sims, name):
    scenario, result, model, sims = demo_sims[name]
    m = _metrics(demo_sims, name)
    pl = scenario.planner
    avoiding = m["paths"]["avoiding"]
    assert m["clean"] and avoiding["verdict"] == {"clean": True, "faults": []}
    assert avoiding["min_planned_clearance_m"] >= pl.clearance
    assert avoiding["min_planned_floor_distance_m"] >= pl.floor_margin
    assert avoiding["min_planned_self_distance_m"] >= pl.self_margin
    assert m["paths"]["shortest"]["min_planned_clearance_m"] < 0  # the demo's point
    for path in PATHS:
        p = m["paths"][path]
        for key in ("peak_velocity_rad_s", "peak_acceleration_rad_s2"):
            assert np.all(np.asarray(p[key]["planned"]) <= np.asarray(p[key]["limit"]) * (1 + 1e-9))
    assert m["overheads"]["path_length_ratio"] > 1.0 and m["overheads"]["time_ratio"] >= 1.0
    # The demos' straight lines are smooth joint paths (issue 10's crawling lines had 1.9e4).
    curv = m["paths"]["shortest"]["segment_max_path_curvature"]
    assert all(c is not None and 0 < c < 1e3 for c in curv), curv
    from planners.segments import CartesianSegment

    seg = result.shortest.trajectory.segments[0]
    assert isinstance(seg, CartesianSegment)
    s = np.linspace(0, 1, 20001)  # the spline's own curvature, densely: the knots hold its peak
    assert np.abs(seg.path.spline(s, 2)).max() <= curv[0] * (1 + 1e-9)


def test_a_deliberate_regression_is_caught(demo_sims):
    """A timing rule 5 % off moves every duration by 5 %: the bands must not let it pass."""
    expected = json.loads((GOLDEN / "puma_shelf.json").read_text())
    actual = golden_subset(_metrics(demo_sims, "puma_shelf"))
    for name in PATHS:
        r = actual["relative"][name]
        r["segment_durations_s"] = [1.05 * d for d in r["segment_durations_s"]]
        r["total_time_s"] *= 1.05
    problems = _compare(actual, expected)
    assert any(p.startswith("shortest.segment_durations_s") for p in problems)
    actual = golden_subset(_metrics(demo_sims, "puma_shelf"))
    actual["exact"]["avoiding"]["via_points"][0] += 1
    assert _compare(actual, expected)


def update() -> None:
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from conftest import plan_demos, simulate_demos

    sims = simulate_demos(plan_demos())
    for name in DEMOS:
        (GOLDEN / f"{name}.json").write_text(
            json.dumps(golden_subset(_metrics(sims, name)), indent=2) + "\n"
        )
        print(f"updated {GOLDEN / name}.json")


if __name__ == "__main__" and "--update" in sys.argv:
    update()
