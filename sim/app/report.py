"""``armsim report DIR``: a sweep's ``results.sqlite`` summarised for a reviewer.

* Per robot x settings: runs, success % and clean-in-simulation % (with Wilson 95 %
  intervals), planning time median with its bootstrap 95 % interval, p98, and the overheads
  (avoiding / shortest) over all planned runs and over the runs where the shortest path is a
  real baseline (its straight lines kept, the floor untouched), the paper's beside them.
* Paired comparisons: runs that share a scenario file and seed across settings (or methods),
  each setting against the robot's first: the median of per-run ratios with its bootstrap
  interval, and wins / ties (within 1 %) / losses.
* Failure reasons: the messages of every failed run in classes (numbers and paths taken out),
  with counts and an example run id.

Written to the console, ``DIR/report.md``, ``DIR/report.html`` (one self-contained page: the
figures embedded), PNG figures, ``DIR/results.csv`` and, with pyarrow, ``results.parquet``.
The bootstrap draws from a fixed seed: the same database gives the same report.
"""

from __future__ import annotations

import base64
import csv
import html
import re
from pathlib import Path

import numpy as np

from planners.errors import ArmsimError
from sim.app.results import COLUMNS, ResultsDB

PAPER_LENGTH_OVERHEAD = {"puma560": 1.36, "vx300": 1.07}  # Robot 1, Robot 2 (Tables 2, 3)
BOOTSTRAP = 2000  # resamples per interval
SEED = 20240607  # the bootstrap's seed (a report is a function of its database)
TIE = 0.01  # a paired ratio within 1 % of 1 is a tie
PLANNED = ("ok", "not clean")


def bootstrap_median(x: np.ndarray, rng: np.random.Generator) -> tuple[float, float, float]:
    """(median, low, high): the median of ``x`` and its percentile-bootstrap 95 % interval
    (nan for no data; the median itself for one value)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return (float("nan"),) * 3
    med = median(x)
    if x.size == 1:
        return med, med, med
    meds = np.median(x[rng.integers(0, x.size, (BOOTSTRAP, x.size))], axis=1)
    lo, hi = np.percentile(meds, [2.5, 97.5])
    return med, float(lo), float(hi)


def median(x: np.ndarray) -> float:
    """The median of ``x``'s finite values (nan for none): :func:`bootstrap_median`'s, without
    the interval."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def wilson(k: int, n: int) -> tuple[float, float]:
    """Wilson score 95 % interval [%] of a proportion k / n."""
    if n == 0:
        return float("nan"), float("nan")
    z, p = 1.959964, k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return 100 * max(0.0, centre - half), 100 * min(1.0, centre + half)


def _robot(row: dict) -> str:
    return row["robot"] or "(not loaded)"


def _settings(row: dict) -> str:
    return row["settings"] or "{}"


def _baseline(row: dict) -> bool:
    """The shortest path is the paper's baseline: its lines kept, the floor untouched."""
    return row["shortest_fallbacks"] == 0 and row["shortest_contacts_floor"] == 0


def summarise(rows: list[dict]) -> list[dict]:
    rng = np.random.default_rng(SEED)
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((_robot(r), _settings(r)), []).append(r)
    out = []
    for (robot, settings), rs in sorted(groups.items()):
        planned = [r for r in rs if r["status"] in PLANNED]
        clean = [r for r in rs if r["status"] == "ok"]
        base = [r for r in planned if _baseline(r)]

        def col(runs, key):
            return np.array([r[key] for r in runs if r[key] is not None], dtype=float)

        t = col(planned, "planning_s")
        med, lo, hi = bootstrap_median(t, rng)
        out.append(
            {
                "robot": robot,
                "settings": settings,
                "runs": len(rs),
                "planned": len(planned),
                "success_pct": 100.0 * len(planned) / len(rs),
                "success_ci": wilson(len(planned), len(rs)),
                "clean_pct": 100.0 * len(clean) / len(rs),
                "clean_ci": wilson(len(clean), len(rs)),
                "planning_median_s": med,
                "planning_ci_s": (lo, hi),
                "planning_p98_s": float(np.percentile(t, 98)) if t.size else float("nan"),
                "length_overhead_median": median(col(planned, "length_overhead")),
                "time_overhead_median": median(col(planned, "time_overhead")),
                "baseline_runs": len(base),
                "baseline_length_overhead": bootstrap_median(col(base, "length_overhead"), rng),
                "paper_length_overhead": PAPER_LENGTH_OVERHEAD.get(robot),
                "contacts_per_run": float(np.mean([(r["contacts_obstacle"] or 0)
                                                   + (r["contacts_floor"] or 0)
                                                   + (r["contacts_self"] or 0)
                                                   for r in planned])) if planned else float("nan"),  # fmt: skip
                "planning_times": t,
                "length_overheads": col(planned, "length_overhead"),
                "time_overheads": col(planned, "time_overhead"),
            }
        )
    return out


def paired(rows: list[dict]) -> list[dict]:
    """Each setting against its robot's first, on the runs both planned from the same scenario
    file and seed: per-run ratios (other / first) of planning time and path length."""
    rng = np.random.default_rng(SEED + 1)
    by_robot: dict[str, dict[str, dict[tuple, dict]]] = {}
    for r in rows:
        if r["status"] in PLANNED:
            key = (r["source"], r["seed"])
            by_robot.setdefault(_robot(r), {}).setdefault(_settings(r), {})[key] = r
    out = []
    for robot, by_setting in sorted(by_robot.items()):
        names = sorted(by_setting)
        first = names[0]
        for other in names[1:]:
            shared = sorted(by_setting[first].keys() & by_setting[other].keys())
            if not shared:
                continue
            for metric, key in (("planning time", "planning_s"), ("path length", "avoiding_length_m")):
                ratio = np.array([by_setting[other][k][key] / by_setting[first][k][key]
                                  for k in shared if by_setting[first][k][key]], float)  # fmt: skip
                med, lo, hi = bootstrap_median(ratio, rng)
                out.append({
                    "robot": robot, "baseline": first, "other": other, "metric": metric,
                    "pairs": int(ratio.size), "median_ratio": med, "ci": (lo, hi),
                    "wins": int(np.sum(ratio < 1 - TIE)), "ties": int(np.sum(np.abs(ratio - 1) <= TIE)),
                    "losses": int(np.sum(ratio > 1 + TIE)),
                })  # fmt: skip
    return out


def reason_class(message: str | None) -> str:
    """A failure message without what varies between runs: the file, numbers, lists."""
    text = (message or "(no message)").strip()
    text = re.sub(r"^\S+\.(toml|urdf|xml): ", "", text)
    text = re.sub(r"\[[^\]]*\]", "[...]", text)
    text = re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "N", text)
    return text[:110]


def failures(rows: list[dict]) -> list[dict]:
    classes: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        if r["status"] not in PLANNED:
            classes.setdefault((r["status"], reason_class(r["message"])), []).append(r)
    return [{"status": st, "reason": why, "count": len(rs), "example": rs[0]["run_id"]}
            for (st, why), rs in sorted(classes.items(), key=lambda kv: -len(kv[1]))]  # fmt: skip


def _num(x: float, fmt: str = ".2f") -> str:
    return "–" if x is None or not np.isfinite(x) else format(x, fmt)


def _tables(summary, pairs, fails) -> list[tuple[str, list[str], list[list[str]]]]:
    """(title, header, rows) of every table, for markdown and HTML alike."""
    groups = [[
        s["robot"], s["settings"], str(s["runs"]),
        f"{s['success_pct']:.1f} ({_num(s['success_ci'][0], '.0f')}–{_num(s['success_ci'][1], '.0f')})",
        f"{s['clean_pct']:.1f} ({_num(s['clean_ci'][0], '.0f')}–{_num(s['clean_ci'][1], '.0f')})",
        f"{_num(s['planning_median_s'])} ({_num(s['planning_ci_s'][0])}–{_num(s['planning_ci_s'][1])})",
        _num(s["planning_p98_s"]),
        _num(s["length_overhead_median"], ".3f"),
        f"{_num(s['baseline_length_overhead'][0], '.3f')} ({s['baseline_runs']})",
        str(s["paper_length_overhead"] or "–"),
        _num(s["time_overhead_median"], ".3f"),
        _num(s["contacts_per_run"], ".1f"),
    ] for s in summary]  # fmt: skip
    out = [("Per robot and settings",
            ["robot", "settings", "runs", "success % (95 % CI)", "clean % (95 % CI)",
             "planning median [s] (95 % CI)", "planning p98 [s]", "length overhead, all",
             "length overhead, baseline runs (n)", "paper", "time overhead", "contacts / run"],
            groups)]  # fmt: skip
    if pairs:
        out.append(("Paired comparisons (same scenario file and seed; ratio = other / first)",
                    ["robot", "first", "other", "metric", "pairs", "median ratio (95 % CI)",
                     "wins / ties / losses"],
                    [[p["robot"], p["baseline"], p["other"], p["metric"], str(p["pairs"]),
                      f"{_num(p['median_ratio'], '.3f')} ({_num(p['ci'][0], '.3f')}–{_num(p['ci'][1], '.3f')})",
                      f"{p['wins']} / {p['ties']} / {p['losses']}"] for p in pairs]))  # fmt: skip
    if fails:
        out.append(("Failure reasons", ["status", "reason (numbers as N)", "runs", "example run"],
                    [[f["status"], f["reason"], str(f["count"]), f["example"]] for f in fails]))
    return out


def _markdown(tables) -> str:
    text = ""
    for title, head, rows in tables:
        text += f"\n## {title}\n\n| " + " | ".join(head) + " |\n|" + "---|" * len(head) + "\n"
        text += "".join("| " + " | ".join(c.replace("|", "\\|") for c in r) + " |\n" for r in rows)
    return text


def _html(folder: Path, tables, figures: list[Path], notes: list[str]) -> str:
    parts = [f"<h1>Sweep report: {html.escape(str(folder))}</h1>"]
    parts += [f"<p>{html.escape(n)}</p>" for n in notes]
    for title, head, rows in tables:
        parts.append(f"<h2>{html.escape(title)}</h2><table><thead><tr>"
                     + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr></thead><tbody>"
                     + "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>"
                               for r in rows) + "</tbody></table>")  # fmt: skip
    for fig in figures:
        data = base64.b64encode(fig.read_bytes()).decode()
        parts.append(f'<figure><img alt="{fig.stem}" src="data:image/png;base64,{data}">'
                     f"<figcaption>{fig.stem.replace('_', ' ')}</figcaption></figure>")  # fmt: skip
    style = ("body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;"
             "margin:1em 0}td,th{border:1px solid #bbb;padding:4px 8px;font-size:13px}"
             "th{background:#eee}img{max-width:100%}")  # fmt: skip
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>armsim sweep report</title>"
            f"<style>{style}</style></head><body>{''.join(parts)}</body></html>\n")  # fmt: skip


def _plots(summary: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label = [f"{s['robot']} {s['settings']}" for s in summary]
    drawn = [s for s in summary if s["planning_times"].size]
    paths = []
    if drawn:  # (an all-failed sweep has no times to draw)
        fig, ax = plt.subplots(figsize=(7, 4))
        for s, name in zip(summary, label, strict=True):
            t = np.sort(s["planning_times"])
            if t.size:
                ax.step(t, np.arange(1, t.size + 1) / t.size, where="post", label=name)
        ax.set_xscale("log")
        from matplotlib.ticker import NullFormatter

        ax.xaxis.set_minor_formatter(NullFormatter())  # (minor labels ran into each other)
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
            if s["length_overheads"].size:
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
    """Write report.md, report.html, the plots, results.csv (and .parquet) -> (markdown,
    summary)."""
    folder = Path(folder)
    db_path = folder / "results.sqlite"
    if not db_path.is_file():
        raise ArmsimError(f"{db_path}: no such sweep database (run armsim sweep first)")
    db = ResultsDB(db_path)
    rows = db.rows()
    db.close()
    if not rows:
        raise ArmsimError(f"{db_path}: no runs recorded yet")
    summary, pairs, fails = summarise(rows), paired(rows), failures(rows)
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    notes = [
        f"{len(rows)} runs: " + ", ".join(f"{v} {k}" for k, v in sorted(statuses.items())) + ".",
        "Intervals: 95 %, Wilson for percentages, a percentile bootstrap "
        f"({BOOTSTRAP} resamples, fixed seed) for medians.",
        "Overheads are avoiding / shortest. The shortest path is the paper's baseline only where "
        "its Cartesian lines were kept (not replaced by joint quintics where a line leaves the "
        "reach or the joint range) and it stayed off the floor; elsewhere it is another path, "
        "and its ratio can fall below 1. The 'baseline runs' column counts and uses only those.",
    ]
    tables = _tables(summary, pairs, fails)
    text = f"# Sweep report: {folder}\n\n" + "\n\n".join(notes) + "\n" + _markdown(tables)
    plots = _plots(summary, folder)
    text += "\n" + "\n".join(f"![{p.stem}]({p.name})" for p in plots) + "\n"
    (folder / "report.md").write_text(text)
    (folder / "report.html").write_text(_html(folder, tables, plots, notes))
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
