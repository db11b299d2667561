"""The results store: one SQLite row per finished run (docs/interface.md "Reproduction").

Table ``runs``: ``key`` (PRIMARY KEY, ``compare.sweep.Run.key``), ``kind``, ``method``,
``inputs`` (JSON: scenario spec and hash, settings, position or mission), ``outputs``
(JSON: every number the run produced), ``wall_time_s`` and ``finished_at``. A row is
written once, after its run completed, in its own transaction (``INSERT OR IGNORE``): a
process killed at any moment leaves either the whole row or none, and a re-run skips the
keys already present, so resuming never loses or duplicates a row. The database runs in
WAL mode so figure scripts can read while a sweep writes.

Table ``failures`` keeps the last error of a run that raised; failed keys are not
"finished" and are retried by the next sweep.

A file that is not a sound SQLite database (garbage, truncated, a corrupt page behind a
valid header) is an ``InputError`` naming it: opening runs ``PRAGMA quick_check``, and any
later "malformed" error of a query is reported the same way; so is a path that cannot be
opened as a database at all (a folder, a folder that cannot be created or written).
"""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path

from formulations.core.errors import InputError
from formulations.core.result import json_value

SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    method TEXT NOT NULL,
    inputs TEXT NOT NULL,
    outputs TEXT NOT NULL,
    wall_time_s REAL NOT NULL,
    finished_at REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS failures (
    key TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    method TEXT NOT NULL,
    inputs TEXT NOT NULL,
    error TEXT NOT NULL,
    failed_at REAL NOT NULL
);
"""


def dumps(obj) -> str:
    """Canonical JSON (sorted keys, no whitespace); non-finite floats become null."""
    return json.dumps(json_value(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


class Store:
    """An SQLite results store (a file, created with its tables on first use)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        with self.checked(), _unusable(self.path):
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
            problems = [r[0] for r in self._db.execute("PRAGMA quick_check").fetchall()]
            if problems != ["ok"]:
                raise sqlite3.DatabaseError(f"database disk image is malformed ({problems[0]})")
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(SCHEMA)

    def checked(self):
        """A context that reports a damaged database file as an InputError naming it."""
        return _Damaged(self.path)

    def close(self) -> None:
        self._db.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def finished(self, keys=None) -> set[str]:
        """The keys with a row (all, or those among ``keys``)."""
        with self.checked():
            rows = self._db.execute("SELECT key FROM runs").fetchall()
        done = {r[0] for r in rows}
        return done if keys is None else done & set(keys)

    def add(self, key: str, kind: str, method: str, inputs: dict, outputs: dict, wall_time_s: float) -> bool:
        """Write one finished run in one transaction; False if the key was already there."""
        with self.checked(), _transaction(self._db):
            cur = self._db.execute(
                "INSERT OR IGNORE INTO runs (key, kind, method, inputs, outputs, wall_time_s, finished_at) VALUES (?, ?, ?, ?, ?, ?, ?)",
                (key, kind, method, dumps(inputs), dumps(outputs), float(wall_time_s), time.time()),
            )
            self._db.execute("DELETE FROM failures WHERE key = ?", (key,))
        return cur.rowcount == 1

    def fail(self, key: str, kind: str, method: str, inputs: dict, error: str) -> None:
        """Record (replace) the error of a run that raised; the key stays unfinished."""
        with self.checked(), _transaction(self._db):
            self._db.execute(
                "INSERT OR REPLACE INTO failures (key, kind, method, inputs, error, failed_at) VALUES (?, ?, ?, ?, ?, ?)",
                (key, kind, method, dumps(inputs), error, time.time()),
            )

    def get(self, keys) -> dict[str, dict]:
        """``key -> {"key", "kind", "method", "inputs", "outputs", "wall_time_s"}`` for the finished keys."""
        keys = list(dict.fromkeys(keys))
        out = {}
        with self.checked():
            self._get_into(out, keys)
        return out

    def _get_into(self, out: dict, keys: list) -> None:
        for i in range(0, len(keys), 500):
            chunk = keys[i:i + 500]
            marks = ",".join("?" * len(chunk))
            for row in self._db.execute(
                f"SELECT key, kind, method, inputs, outputs, wall_time_s FROM runs WHERE key IN ({marks})", chunk,
            ):
                out[row[0]] = {"key": row[0], "kind": row[1], "method": row[2], "inputs": json.loads(row[3]),
                               "outputs": json.loads(row[4]), "wall_time_s": row[5]}

    def rows(self) -> list[dict]:
        """Every finished row, ordered by key."""
        with self.checked():
            keys = [r[0] for r in self._db.execute("SELECT key FROM runs ORDER BY key")]
        found = self.get(keys)
        return [found[k] for k in keys]

    def failures(self) -> dict[str, str]:
        """``key -> error`` of the runs whose last attempt raised."""
        with self.checked():
            return dict(self._db.execute("SELECT key, error FROM failures").fetchall())

    def count(self) -> int:
        with self.checked():
            return self._db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]


class _Damaged:
    """Map ``sqlite3.DatabaseError`` proper (malformed image, not a database; not its
    subclasses such as a locked database) to an InputError naming the file."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is sqlite3.DatabaseError:
            raise InputError(f"{self.path}: not a sound results store ({exc}); move it aside or pass another --db") from None
        return False


class _unusable:
    """Map a store that cannot be opened at all (a folder, a path that cannot be created or
    written: ``sqlite3.OperationalError``, ``OSError``) to an InputError naming the file."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and issubclass(exc_type, (sqlite3.OperationalError, OSError)):
            what = "a folder, not a file" if self.path.is_dir() else getattr(exc, "strerror", None) or exc
            raise InputError(f"{self.path}: cannot open the results store ({what})") from None
        return False


class _transaction:
    """``BEGIN IMMEDIATE`` ... ``COMMIT`` (``ROLLBACK`` on error) on an autocommit connection."""

    def __init__(self, db: sqlite3.Connection):
        self.db = db

    def __enter__(self):
        self.db.execute("BEGIN IMMEDIATE")

    def __exit__(self, exc_type, exc, tb):
        self.db.execute("ROLLBACK" if exc_type else "COMMIT")
        return False


class NodeStore:
    """A ``Store`` as the node cache of a stream (``formulations.stream.nodes``): one row of
    kind ``stream-node`` per solved node, so an interrupted stream resumes without solving
    its nodes again."""

    KIND = "stream-node"

    def __init__(self, store: Store):
        self.store = store

    def load(self, keys) -> dict[str, dict]:
        return {key: row["outputs"] for key, row in self.store.get(keys).items()}

    def save(self, key: str, inputs: dict, outputs: dict) -> None:
        self.store.add(key, self.KIND, inputs["assign"], inputs, outputs, float(outputs.get("solve_time_s", 0.0)))
