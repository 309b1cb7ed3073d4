"""A sweep's results: ``DIR/results.sqlite`` (table ``runs``, :data:`COLUMNS`, written by the
driver only, a row committed alone) and ``DIR/attempts/<run_id>`` (a line per start of a run,
by any worker: how many times it was really tried)."""

from __future__ import annotations

import os
import sqlite3
import time
from pathlib import Path

from planners.errors import SweepError

COLUMNS = {
    "run_id": "TEXT PRIMARY KEY",
    "scenario": "TEXT",
    "source": "TEXT",
    "robot": "TEXT",
    "seed": "INTEGER",
    "settings": "TEXT",  # JSON of the --set overrides of this run
    "method": "TEXT",
    "status": "TEXT",
    "message": "TEXT",
    "planning_s": "REAL",
    "simulation_s": "REAL",
    "total_s": "REAL",
    "shortest_length_m": "REAL",
    "avoiding_length_m": "REAL",
    "shortest_time_s": "REAL",
    "avoiding_time_s": "REAL",
    "length_overhead": "REAL",
    "time_overhead": "REAL",
    "min_clearance_m": "REAL",
    "contacts_obstacle": "INTEGER",
    "contacts_floor": "INTEGER",
    "contacts_self": "INTEGER",
    "max_tracking_rad": "REAL",
    "tracking_over_bound": "REAL",
    "peak_velocity_over_limit": "REAL",
    "peak_acceleration_over_limit": "REAL",
    "shortest_clean": "INTEGER",  # the shortest path's own verdict, obstacle contacts aside
    "shortest_fallbacks": "INTEGER",  # its Cartesian lines that became joint quintics
    "shortest_contacts_floor": "INTEGER",
    "shortest_contacts_obstacle": "INTEGER",
    "attempts": "INTEGER",
    "finished_at": "REAL",
}
STATUSES = ("ok", "not clean", "planning error", "user error", "crash")


ATTEMPTS = "attempts"  # DIR/attempts/<run_id>: one line per start of the run, by any worker


def note_attempt(out: Path, run_id: str) -> int:
    """Record that a worker starts ``run_id`` -> how many times it has been started (this
    one included). (What an earlier attempt left half-written, if its worker died, the run's
    own job removes: :func:`sim.app.output.remove_leftovers`.)"""
    folder = out / ATTEMPTS
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / run_id
    with open(path, "a") as f:  # O_APPEND: one short line per write, never interleaved
        f.write(f"{os.getpid()} {time.time()}\n")
    return len(path.read_text().splitlines())


def attempts_of(out: Path, run_id: str) -> int:
    """How many times ``run_id`` was started (0 if never)."""
    path = Path(out) / ATTEMPTS / run_id
    return len(path.read_text().splitlines()) if path.exists() else 0


class ResultsDB:
    """``DIR/results.sqlite``: table ``runs`` (:data:`COLUMNS`), written by the driver only. A
    file that is not such a database raises SweepError naming it (nothing is changed)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        try:
            self.conn = sqlite3.connect(self.path)
            self.conn.execute("PRAGMA journal_mode=WAL")
            cols = ", ".join(f'"{c}" {t}' for c, t in COLUMNS.items())
            self.conn.execute(f"CREATE TABLE IF NOT EXISTS runs ({cols})")
            names = {r[1] for r in self.conn.execute("PRAGMA table_info(runs)")}
            for c in COLUMNS:  # a database of an earlier armsim gains the columns added since
                if c not in names:
                    self.conn.execute(f'ALTER TABLE runs ADD COLUMN "{c}" {COLUMNS[c]}')
                    names.add(c)
            self.conn.commit()
        except sqlite3.DatabaseError as exc:
            raise SweepError(
                f"{self.path}: not a results database ({exc}); nothing was changed"
            ) from None
        if names != set(COLUMNS):
            self.conn.close()
            raise SweepError(
                f"{self.path}: its table 'runs' has other columns than this armsim's "
                f"(missing {sorted(set(COLUMNS) - names)}); sweep into another folder"
            )

    def done(self) -> set[str]:
        return {r[0] for r in self.conn.execute("SELECT run_id FROM runs")}

    def statuses(self) -> dict[str, str]:
        return dict(self.conn.execute("SELECT run_id, status FROM runs"))

    def add(self, row: dict) -> None:
        """Record ``row``, replacing an earlier row of the same run (a retry, a re-render)."""
        cols = list(COLUMNS)
        marks = ", ".join("?" for _ in cols)
        names = ", ".join(f'"{c}"' for c in cols)
        with self.conn:  # one transaction per row: a row is there whole or not at all
            self.conn.execute(
                f"INSERT OR REPLACE INTO runs ({names}) VALUES ({marks})",
                [row.get(c) for c in cols],
            )

    def rows(self) -> list[dict]:
        cur = self.conn.execute("SELECT * FROM runs ORDER BY run_id")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r, strict=True)) for r in cur]

    def close(self) -> None:
        self.conn.close()


