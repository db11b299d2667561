"""The OMPL benchmark database: the schema Planner Arena reads, and the rows round trip."""

from __future__ import annotations

import sqlite3

import numpy as np

from benchmarks.planner_arena import RUN_COLUMNS, STATUS, BenchmarkDatabase
from formulations.core.grid import Grid
from formulations.paths import euclid, exact

#: What ``ompl_benchmark_statistics.py`` creates and Planner Arena queries.
TABLES = {
    "experiments": ["id", "name", "totaltime", "timelimit", "memorylimit", "runcount", "version", "hostname",
                    "cpuinfo", "date", "seed", "setup"],
    "plannerConfigs": ["id", "name", "settings"],
    "enums": ["name", "value", "description"],
    "progress": ["runid", "time"],
}


def test_tiny_database_has_the_planner_arena_schema_and_reads_back(tmp_path):
    grid = Grid(np.zeros((12, 9), dtype=bool), 1.0)
    results = [exact.plan(grid, (1, 1), (10, 7)), euclid.plan(grid, (1, 1), (10, 7))]
    path = tmp_path / "bench.db"
    with BenchmarkDatabase(path) as db:
        e = db.experiment("empty 12x9", timelimit=1.0, runcount=1, seed=3, setup={"map": "empty"})
        for res in results:
            db.add_run(e, res, {"phi": 2.0}, memory_mb=1.5, progress=[(0.0, 20.0), (0.1, res.length)])
    conn = sqlite3.connect(path)
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert {"experiments", "plannerConfigs", "enums", "runs", "progress"} <= tables
    for table, columns in TABLES.items():
        present = [r[1] for r in conn.execute(f"PRAGMA table_info({table})")]
        assert present[: len(columns)] == columns, table
    runs = {r[1]: r[2] for r in conn.execute("PRAGMA table_info(runs)")}
    assert list(runs)[:3] == ["id", "experimentid", "plannerid"]
    assert {k: runs[k] for k in RUN_COLUMNS} == RUN_COLUMNS
    assert [d for (d,) in conn.execute("SELECT description FROM enums WHERE name = 'status' ORDER BY value")] == list(STATUS)
    rows = conn.execute(
        "SELECT plannerConfigs.name, solved, solution_length, enums.description, solution_R, lower_bound, memory, "
        "experiments.name FROM runs JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id "
        "JOIN experiments ON runs.experimentid = experiments.id "
        "JOIN enums ON enums.name = 'status' AND enums.value = runs.status ORDER BY runs.id").fetchall()
    assert rows == [
        ("exact", 1, results[0].length, "Exact solution", results[0].R, None, 1.5, "empty 12x9"),
        ("euclid", 0, results[1].length, "Lower bound", None, results[1].length, 1.5, "empty 12x9"),
    ]
    assert conn.execute("SELECT count(*) FROM progress").fetchone()[0] == 4


def test_appending_reuses_planner_configs(tmp_path):
    grid = Grid(np.zeros((5, 5), dtype=bool), 1.0)
    res = euclid.plan(grid, (0, 0), (4, 4))
    for _ in range(2):
        with BenchmarkDatabase(tmp_path / "b.db") as db:
            db.add_run(db.experiment("e", timelimit=1.0), res, {})
    conn = sqlite3.connect(tmp_path / "b.db")
    assert conn.execute("SELECT count(*) FROM plannerConfigs").fetchone()[0] == 1
    assert conn.execute("SELECT count(*) FROM runs").fetchone()[0] == 2
