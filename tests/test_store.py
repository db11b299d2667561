"""The SQLite results store: one row per key, transactional writes, failures retried."""

from __future__ import annotations

import math
import sqlite3

import pytest

from compare.store import Store, _transaction, dumps


def test_add_get_and_no_duplicates(tmp_path):
    with Store(tmp_path / "r.sqlite") as st:
        assert st.add("k1", "solve", "ran", {"a": 1}, {"objective": 2.5, "history": [3.0, 2.5]}, 0.1)
        assert not st.add("k1", "solve", "ran", {"a": 1}, {"objective": 99.0}, 0.2)  # finished keys are kept
        assert st.add("k2", "plan", "exact", {}, {"R": 3.0}, 0.0)
        assert st.count() == 2
        assert st.finished() == {"k1", "k2"}
        assert st.finished(["k2", "k3"]) == {"k2"}
        got = st.get(["k1", "k3"])
        assert set(got) == {"k1"} and got["k1"]["outputs"] == {"objective": 2.5, "history": [3.0, 2.5]}
    with Store(tmp_path / "r.sqlite") as st:  # persisted
        assert [r["key"] for r in st.rows()] == ["k1", "k2"]


def test_wal_mode_and_primary_key(tmp_path):
    with Store(tmp_path / "r.sqlite") as st:
        st.add("k", "solve", "ran", {}, {}, 0.0)
    db = sqlite3.connect(tmp_path / "r.sqlite")
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    with pytest.raises(sqlite3.IntegrityError):
        db.execute("INSERT INTO runs VALUES ('k', 'solve', 'ran', '{}', '{}', 0, 0)")


def test_failed_transaction_leaves_no_row(tmp_path):
    with Store(tmp_path / "r.sqlite") as st:
        with pytest.raises(RuntimeError), _transaction(st._db):
            st._db.execute("INSERT INTO runs VALUES ('x', 'solve', 'ran', '{}', '{}', 0, 0)")
            raise RuntimeError("killed mid-write")
        assert st.count() == 0


def test_failures_are_retried_and_cleared(tmp_path):
    with Store(tmp_path / "r.sqlite") as st:
        st.fail("k", "solve", "ga", {}, "ValueError: boom")
        assert st.failures() == {"k": "ValueError: boom"}
        assert st.finished() == set()
        st.add("k", "solve", "ga", {}, {"objective": 1.0}, 0.0)
        assert st.failures() == {} and st.finished() == {"k"}


def test_canonical_json_and_non_finite():
    import numpy as np

    assert dumps({"b": 1, "a": [np.float64(2.0), math.inf]}) == '{"a":[2.0,null],"b":1}'
    assert dumps({"x": np.arange(2)}) == '{"x":[0,1]}'


def test_reader_while_writer(tmp_path):
    with Store(tmp_path / "r.sqlite") as writer, Store(tmp_path / "r.sqlite") as reader:
        for i in range(20):
            writer.add(f"k{i}", "solve", "ran", {}, {"i": i}, 0.0)
            assert reader.count() == i + 1
