"""Golden metrics of the demo scenarios: a change that moves them must update them on purpose.

Update with ``python tests/test_golden.py --update`` and say why in the commit.
"""

import json
import sys
from pathlib import Path

import pytest

GOLDEN = Path(__file__).resolve().parent / "golden"
DEMOS = ["puma_shelf", "vx300_table"]


def golden_subset(metrics: dict) -> dict:
    out = {}
    for name in ("shortest", "obstacle"):
        p = metrics["paths"][name]
        c = p["contacts"]["robot_obstacle"]
        out[name] = {
            "segment_durations_s": p["segment_durations_s"],
            "total_time_s": p["total_time_s"],
            "ee_path_length_m": p["ee_path_length_m"]["planned"],
            "tracked_path_length_m": p["ee_path_length_m"]["tracked"],
            "min_planned_clearance_m": p["min_planned_clearance_m"],
            "via_points": [len(v) for v in p["via_points"]],
            "contact_count": c["count"],
            "contact_steps": c["steps"],
            "first_contact_time_s": c["first_time"],
            "first_contact_link": c["first_link"],
            "first_contact_obstacle": c["first_obstacle"],
        }
    out["path_length_ratio"] = metrics["overheads"]["path_length_ratio"]
    return out


def _metrics(demo_sims, name):
    from sim.metrics import scenario_metrics

    scenario, result, model, sims = demo_sims[name]
    return scenario_metrics(result, sims, None, {})


def _close(actual, expected, key=""):
    if isinstance(expected, dict):
        for k in expected:
            _close(actual[k], expected[k], f"{key}.{k}")
    elif isinstance(expected, list):
        assert len(actual) == len(expected), key
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            _close(a, e, f"{key}[{i}]")
    elif isinstance(expected, bool) or expected is None or isinstance(expected, str):
        assert actual == expected, key
    elif isinstance(expected, int):
        # Contact counts: the same contacts, give or take a few steps at a contact's edge.
        assert abs(actual - expected) <= max(2, 0.02 * expected), (key, actual, expected)
    else:
        assert actual == pytest.approx(expected, rel=1e-6, abs=1e-9), (key, actual, expected)


@pytest.mark.parametrize("name", DEMOS)
def test_demo_metrics_match_golden(demo_sims, name):
    expected = json.loads((GOLDEN / f"{name}.json").read_text())
    _close(golden_subset(_metrics(demo_sims, name)), expected)


if __name__ == "__main__" and "--update" in sys.argv:
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from conftest import demo_plans, demo_sims  # noqa: E402

    sims = demo_sims.__wrapped__(demo_plans.__wrapped__())
    for name in DEMOS:
        (GOLDEN / f"{name}.json").write_text(
            json.dumps(golden_subset(_metrics(sims, name)), indent=2) + "\n"
        )
        print(f"updated {GOLDEN / name}.json")
