"""OMPL benchmark databases: our planners' runs next to OMPL's, readable by Planner Arena.

The schema is the one OMPL's ``ompl_benchmark_statistics.py`` creates from benchmark logs
(and Planner Arena, plannerarena.org, reads): tables ``experiments`` (one per problem),
``plannerConfigs`` (name + settings), ``enums`` (descriptions of ENUM columns),
``runs`` (one row per planner call: ``experimentid``, ``plannerid`` and one column per
run property, typed REAL / INTEGER / BOOLEAN / ENUM) and ``progress`` (``runid``,
``time`` and per-time properties). Run properties use OMPL's names (spaces become
underscores): ``time`` (s), ``solved``, ``solution_length``, ``status`` (OMPL's
``PlannerStatus`` descriptions, plus ours "Lower bound" for the Euclidean bound, which is
not a path), ``approximate_solution``, ``memory`` (MB, NULL when not measured); ours:
``solution_R`` (paper eq. 3) and ``lower_bound``. Every planner's row carries the same
fields, so exact, euclid, ACO and the OMPL planners are compared column by column.
``progress`` holds ``best_cost`` over the run's own clock where a planner reports one
(none of ours does; the table is created so the file has the schema Planner Arena expects).
"""

from __future__ import annotations

import json
import platform
import sqlite3
from datetime import datetime, timezone
from pathlib import Path

from formulations.core.version import version

#: OMPL's ``PlannerStatus`` descriptions in enum order, then ours.
STATUS = ("Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout",
          "Approximate solution", "Exact solution", "Crash", "Abort", "Infeasible", "Lower bound")
#: Our ``PathResult.status`` -> index in ``STATUS``.
STATUS_OF = {"optimal": 6, "feasible": 6, "time_limit": 4, "bound": 10, "infeasible": 9, "error": 7}
#: Run properties and their types (the ``runs`` columns after ``id, experimentid, plannerid``).
RUN_COLUMNS = {"time": "REAL", "solved": "BOOLEAN", "solution_length": "REAL", "status": "ENUM",
               "approximate_solution": "BOOLEAN", "memory": "REAL", "solution_R": "REAL", "lower_bound": "REAL"}

SCHEMA = """
CREATE TABLE IF NOT EXISTS experiments
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), totaltime REAL, timelimit REAL,
    memorylimit REAL, runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
    date DATETIME, seed INTEGER, setup TEXT);
CREATE TABLE IF NOT EXISTS plannerConfigs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE IF NOT EXISTS enums
    (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value));
CREATE TABLE IF NOT EXISTS runs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
    FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
    FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS progress
    (runid INTEGER, time REAL, best_cost REAL, PRIMARY KEY (runid, time),
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
"""


class BenchmarkDatabase:
    """An ``ompl_benchmark_statistics``-compatible SQLite file (created or appended to)."""

    def __init__(self, path: Path | str):
        self.conn = sqlite3.connect(str(path))
        self.conn.execute("PRAGMA FOREIGN_KEYS = ON")
        self.conn.executescript(SCHEMA)
        present = {row[1] for row in self.conn.execute("PRAGMA table_info(runs)")}
        for name, kind in RUN_COLUMNS.items():
            if name not in present:
                self.conn.execute(f"ALTER TABLE runs ADD {name} {kind}")
        self.conn.executemany("INSERT OR IGNORE INTO enums VALUES (?, ?, ?)",
                              [("status", i, d) for i, d in enumerate(STATUS)])

    def experiment(self, name: str, *, timelimit: float, memorylimit: float = 0.0, runcount: int = 1,
                   totaltime: float = 0.0, seed: int | None = None, setup: dict | None = None) -> int:
        """Add one problem (an ``experiments`` row); its id."""
        cur = self.conn.execute(
            "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, version, hostname, cpuinfo, "
            "date, seed, setup) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (name, totaltime, timelimit, memorylimit, runcount, "uavfog " + version(), platform.node(), platform.processor(),
             datetime.now(timezone.utc).isoformat(timespec="seconds"), seed, json.dumps(setup or {}, sort_keys=True)))
        return int(cur.lastrowid)

    def planner(self, name: str, settings: dict) -> int:
        """The ``plannerConfigs`` id of (name, settings), added if new."""
        text = json.dumps(settings, sort_keys=True, default=str)
        row = self.conn.execute("SELECT id FROM plannerConfigs WHERE name = ? AND settings = ?", (name, text)).fetchone()
        if row:
            return int(row[0])
        return int(self.conn.execute("INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)", (name, text)).lastrowid)

    def add_run(self, experiment_id: int, result, settings: dict, *, memory_mb: float | None = None,
                progress=()) -> int:
        """One planner call (a ``PathResult``) as a ``runs`` row, plus ``(time, best_cost)`` progress samples."""
        values = run_values(result, memory_mb)
        names = ", ".join(["experimentid", "plannerid", *values])
        marks = ", ".join("?" * (len(values) + 2))
        cur = self.conn.execute(f"INSERT INTO runs ({names}) VALUES ({marks})",
                                (experiment_id, self.planner(result.planner, settings), *values.values()))
        run_id = int(cur.lastrowid)
        self.conn.executemany("INSERT INTO progress (runid, time, best_cost) VALUES (?, ?, ?)",
                              [(run_id, float(t), float(c)) for t, c in progress])
        return run_id

    def close(self) -> None:
        self.conn.commit()
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def run_values(result, memory_mb: float | None = None) -> dict:
    """The ``RUN_COLUMNS`` of one ``PathResult``: solved = a flyable path was returned."""
    solved = result.R is not None and result.length is not None
    return {"time": float(result.solve_time_s), "solved": int(solved),
            "solution_length": None if result.length is None else float(result.length),
            "status": STATUS_OF.get(result.status, 0), "approximate_solution": 0, "memory": memory_mb,
            "solution_R": None if result.R is None else float(result.R),
            "lower_bound": None if result.lower_bound is None else float(result.lower_bound)}
