"""``armsim report DIR``: a summary of a sweep's ``results.sqlite`` per robot x settings.

Per group: runs, success % (a path was planned and simulated), clean-in-simulation %, planning
time median / p75 / p98, the path-length and time overheads (avoiding / shortest; the paper's
1.36 and 1.07 beside them) and contacts. Written to the console, ``DIR/report.md``, PNG plots
(planning-time CDF per setting, overhead histograms, success by setting), ``DIR/results.csv``
and, where pyarrow is installed, ``DIR/results.parquet``.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from planners.errors import ArmsimError
from sim.app.sweep import COLUMNS, ResultsDB

PAPER_LENGTH_OVERHEAD = {"puma560": 1.36, "vx300": 1.07}  # Robot 1, Robot 2 (Tables 2, 3)


def _group_key(row: dict) -> tuple[str, str]:
    return row["robot"] or "?", row["settings"] or "{}"


def summarise(rows: list[dict]) -> list[dict]:
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault(_group_key(r), []).append(r)
    out = []
    for (robot, settings), rs in sorted(groups.items()):
        planned = [r for r in rs if r["status"] in ("ok", "not clean")]
        clean = [r for r in rs if r["status"] == "ok"]
        t = np.array([r["planning_s"] for r in planned], dtype=float)
        lo = np.array([r["length_overhead"] for r in planned], dtype=float)
        to = np.array([r["time_overhead"] for r in planned], dtype=float)

        def pct(a, q):
            return float(np.percentile(a, q)) if a.size else float("nan")

        out.append(
            {
                "robot": robot,
                "settings": settings,
                "runs": len(rs),
                "success_pct": 100.0 * len(planned) / len(rs),
                "clean_pct": 100.0 * len(clean) / len(rs),
                "planning_median_s": pct(t, 50),
                "planning_p75_s": pct(t, 75),
                "planning_p98_s": pct(t, 98),
                "length_overhead_median": pct(lo, 50),
                "time_overhead_median": pct(to, 50),
                "paper_length_overhead": PAPER_LENGTH_OVERHEAD.get(robot),
                "contacts_per_run": float(
                    np.mean(
                        [
                            (r["contacts_obstacle"] or 0)
                            + (r["contacts_floor"] or 0)
                            + (r["contacts_self"] or 0)
                            for r in planned
                        ]
                    )
                )
                if planned
                else float("nan"),
                "planning_times": t,
                "length_overheads": lo,
                "time_overheads": to,
            }
        )
    return out


def _markdown(summary: list[dict]) -> str:
    head = (
        "| robot | settings | runs | success % | clean % | planning median / p75 / p98 [s] "
        "| length overhead (paper) | time overhead | contacts / run |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = [
        f"| {s['robot']} | `{s['settings']}` | {s['runs']} | {s['success_pct']:.1f} | "
        f"{s['clean_pct']:.1f} | {s['planning_median_s']:.2f} / {s['planning_p75_s']:.2f} / "
        f"{s['planning_p98_s']:.2f} | {s['length_overhead_median']:.3f} "
        f"({s['paper_length_overhead'] or '-'}) | {s['time_overhead_median']:.3f} | "
        f"{s['contacts_per_run']:.1f} |"
        for s in summary
    ]
    return head + "\n".join(lines) + "\n"


def _plots(summary: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label = [f"{s['robot']} {s['settings']}" for s in summary]
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4))
    for s, name in zip(summary, label, strict=True):
        t = np.sort(s["planning_times"])
        if t.size:
            ax.step(t, np.arange(1, t.size + 1) / t.size, where="post", label=name)
    ax.set_xscale("log")
    ax.set_xlabel("planning time [s]")
    ax.set_ylabel("fraction of planned runs")
    ax.set_title("planning time per run (cumulative)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    paths.append(out / "planning_time_cdf.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for s, name in zip(summary, label, strict=True):
        axes[0].hist(s["length_overheads"], bins=20, alpha=0.5, label=name)
        axes[1].hist(s["time_overheads"], bins=20, alpha=0.5, label=name)
    axes[0].set_xlabel("path length overhead (avoiding / shortest)")
    axes[1].set_xlabel("time overhead (avoiding / shortest)")
    for a in axes:
        a.set_ylabel("runs")
    fig.suptitle("what avoiding the obstacles costs: avoiding path over shortest path")
    axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    paths.append(out / "overheads.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 0.5 * len(summary) + 1.5))
    y = np.arange(len(summary))
    ax.barh(y - 0.2, [s["success_pct"] for s in summary], 0.4, label="planned")
    ax.barh(y + 0.2, [s["clean_pct"] for s in summary], 0.4, label="clean in simulation")
    ax.set_yticks(y, label, fontsize=7)
    ax.set_xlabel("% of runs")
    ax.set_xlim(0, 100)
    ax.set_title("runs planned, and clean in their own simulation")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    paths.append(out / "success.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    return paths


def write_report(folder: Path) -> tuple[str, list[dict]]:
    """Write report.md, the plots, results.csv (and .parquet) -> (markdown, summary)."""
    folder = Path(folder)
    db_path = folder / "results.sqlite"
    if not db_path.is_file():
        raise ArmsimError(f"{db_path}: no such sweep database (run armsim sweep first)")
    db = ResultsDB(db_path)
    rows = db.rows()
    db.close()
    if not rows:
        raise ArmsimError(f"{db_path}: no runs recorded yet")
    summary = summarise(rows)
    text = f"# Sweep report: {folder}\n\n{len(rows)} runs.\n\n" + _markdown(summary)
    statuses = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    text += "\nStatus: " + ", ".join(f"{v} {k}" for k, v in sorted(statuses.items())) + "\n"
    plots = _plots(summary, folder)
    text += "\n" + "\n".join(f"![{p.stem}]({p.name})" for p in plots) + "\n"
    (folder / "report.md").write_text(text)
    with open(folder / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        writer.writeheader()
        writer.writerows(rows)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.Table.from_pylist(rows), folder / "results.parquet")
    except ImportError:
        pass
    return text, summary


def run_cli(args) -> int:
    text, _ = write_report(Path(args.folder))
    if not args.quiet:
        print(text)
    return 0
