"""The user cache (formulations.core.cache, docs/interface.md section 10): ``cache --clear``
removes only what uavfog wrote, numba never writes into the package, a warm-up and a clear
exclude each other, and an entry is returned only when its digest matches its arrays."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from compare import kernels
from compare.cli import main
from formulations.core import cache
from formulations.core.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = [ROOT / name for name in ("formulations", "heuristics", "compare", "uavfog")]


def _clear(capsys) -> tuple[int, dict | None, str]:
    """``uavfog cache --clear --json`` in this process: exit code, JSON (None on error), stderr."""
    code = main(["cache", "--clear", "--json"])
    out, err = capsys.readouterr()
    return code, json.loads(out) if code == 0 else None, err


def _someone_elses_folder(folder: Path) -> dict[Path, bytes]:
    """A folder of a user's files (notes and a thesis, a sub-folder, a link)."""
    files = {folder / "notes.txt": b"my notes", folder / "thesis.tex": b"\\documentclass{book}",
             folder / "numba" / "mine.py": b"print(1)", folder / "euclid" / "proof.md": b"qed"}
    for path, data in files.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    return files


def _untouched(files: dict[Path, bytes]) -> bool:
    return all(path.is_file() and path.read_bytes() == data for path, data in files.items())


@pytest.mark.parametrize("named", ["absolute", "dot"])
def test_clear_refuses_a_folder_of_someone_elses_files(tmp_path, monkeypatch, capsys, named):
    """It printed ``"removed_files": 2`` and both files were gone (``UAVFOG_CACHE_DIR=.``
    emptied the working folder): now one line, exit 2, and every file is still there."""
    files = _someone_elses_folder(tmp_path)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path) if named == "absolute" else ".")
    code, out, err = _clear(capsys)
    assert (code, out) == (2, None)
    assert err.count("\n") == 1 and "not a uavfog cache folder" in err and "nothing removed" in err
    assert _untouched(files)


def test_clear_empties_uavfogs_parts_and_nothing_else(tmp_path, monkeypatch, capsys):
    """A user's files put into uavfog's cache folder later survive; uavfog's parts are
    emptied, keep their marker, and every entry is gone."""
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    cache.put("tables", "k1", {"a": np.arange(3)})
    cache.put("tables", "k2", {"a": np.arange(4)})
    (cache.user_cache_dir("kernels", "sub") / "x.nbi").write_bytes(b"12345")
    files = _someone_elses_folder(tmp_path)
    assert set(cache.cache_contents()["parts"]) == {"kernels", "tables"}  # not the user's numba/ or euclid/
    code, out, _ = _clear(capsys)
    assert code == 0 and out["removed_files"] == 3
    assert out["parts"] == {"kernels": {"files": 0, "bytes": 0}, "tables": {"files": 0, "bytes": 0}}
    assert _untouched(files) and cache.is_part(tmp_path / "tables")
    assert cache.get("tables", "k1", ("a",)) is None


def test_a_folder_of_parts_uavfog_did_not_mark_is_used_but_not_cleared(tmp_path, monkeypatch, capsys):
    """A folder holding only folders named as uavfog's parts is taken as its cache (so a
    cache written before the markers keeps working), but what it did not create stays."""
    (tmp_path / "numba").mkdir()
    (tmp_path / "numba" / "mine.py").write_text("print(1)")
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    cache.put("euclid", "k1", {"a": np.arange(3)})
    assert cache.get("euclid", "k1", ("a",)) is not None and cache.is_marked(tmp_path)
    code, out, _ = _clear(capsys)
    assert code == 0 and out["removed_files"] == 1 and (tmp_path / "numba" / "mine.py").is_file()


def test_nothing_is_written_into_someone_elses_folder(tmp_path, monkeypatch):
    files = _someone_elses_folder(tmp_path)
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    cache.put("tables", "k1", {"a": np.arange(3)})
    assert cache.get("tables", "k1", ("a",)) is None
    with cache.warming():
        pass
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file()) == sorted(
        p.relative_to(tmp_path) for p in files)


def test_clear_removes_a_link_in_a_part_without_following_it(tmp_path, monkeypatch, capsys):
    """A link inside the cache made ``--clear`` exit 1 (NotADirectoryError); a link is
    removed as a link, and what it points at stays."""
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.txt").write_text("keep")
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "c"))
    part = cache.user_cache_dir("tables")
    (part / "folder-link").symlink_to(outside, target_is_directory=True)
    (part / "file-link").symlink_to(outside / "keep.txt")
    (tmp_path / "c" / "root-link").symlink_to(outside, target_is_directory=True)
    code, out, _ = _clear(capsys)
    assert code == 0 and out["removed_files"] == 2
    assert (outside / "keep.txt").read_text() == "keep" and not os.path.lexists(part / "folder-link")
    assert (tmp_path / "c" / "root-link").is_symlink()  # not a part: left alone


def test_a_cache_folder_reached_through_a_link_is_cleared_as_itself(tmp_path, monkeypatch, capsys):
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real", target_is_directory=True)
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "link"))
    cache.put("tables", "k1", {"a": np.arange(3)})
    code, out, _ = _clear(capsys)
    assert code == 0 and out["removed_files"] == 1 and cache.get("tables", "k1", ("a",)) is None


def test_a_part_that_is_a_link_is_neither_listed_nor_followed(tmp_path, monkeypatch, capsys):
    """A marked folder elsewhere, linked into the cache, is not a part: clearing leaves it."""
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "elsewhere"))
    cache.put("tables", "k1", {"a": np.arange(3)})
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "c"))
    cache.put("mine", "k2", {"a": np.arange(3)})
    (tmp_path / "c" / "tables").symlink_to(tmp_path / "elsewhere" / "tables", target_is_directory=True)
    code, out, _ = _clear(capsys)
    assert code == 0 and out["removed_files"] == 1 and set(out["parts"]) == {"mine"}
    assert (tmp_path / "elsewhere" / "tables" / "k1.npz").is_file()


def test_a_cache_path_that_is_a_file_or_a_link_to_one_is_one_line_exit_2(tmp_path, monkeypatch, capsys):
    target = tmp_path / "file"
    target.write_text("x")
    (tmp_path / "link").symlink_to(target)
    for name in ("file", "link"):
        monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / name))
        code, _, err = _clear(capsys)
        assert code == 2 and err.count("\n") == 1 and "is not a folder" in err
    assert target.read_text() == "x"


def test_a_file_that_cannot_be_removed_is_one_line_exit_2(tmp_path, monkeypatch, capsys):
    """A read-only cache ended in ``PermissionError`` (exit 1). The test runs as any user
    (root may remove read-only files), so the removal itself is refused here."""
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    cache.put("tables", "k1", {"a": np.arange(3)})

    def refuse(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(os, "unlink", refuse)
    code, _, err = _clear(capsys)
    assert code == 2 and err.count("\n") == 1 and "k1.npz: cannot remove it from the cache: Permission denied" in err


HOLD_THE_WARM_UP_LOCK = """
import sys
from formulations.core import cache
with cache.warming():
    print("locked", flush=True)
    sys.stdin.read()
"""


def test_clear_is_refused_while_another_process_warms(tmp_path, monkeypatch, capsys):
    """A ``--clear`` during ``cache --warm`` made the warm-up fail (FileNotFoundError on
    numba's ``.nbi.tmp``): the clear is refused while the warm-up holds its lock, and
    works once it ends."""
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    cache.put("tables", "k1", {"a": np.arange(3)})
    holder = subprocess.Popen([sys.executable, "-c", HOLD_THE_WARM_UP_LOCK], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert holder.stdout.readline() == "locked\n"
        code, _, err = _clear(capsys)
        assert code == 2 and "in use by `uavfog cache --warm`" in err
        assert cache.get("tables", "k1", ("a",)) is not None
    finally:
        holder.communicate("")
    code, out, _ = _clear(capsys)
    assert code == 0 and out["removed_files"] == 1


def _clear_from_a_worker() -> None:
    cache.clear_cache()


def test_the_warm_up_holds_the_lock_in_its_workers(tmp_path, monkeypatch):
    """``kernels.warm`` runs its workloads under the lock: a clear from a worker process is refused."""
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    cache.put("tables", "k1", {"a": np.arange(3)})
    monkeypatch.setattr(kernels, "WORKLOADS", {"clear": _clear_from_a_worker})
    with pytest.raises(InputError, match="in use by `uavfog cache --warm`"):
        kernels.warm(1)


KERNEL_FOLDER = """
import json, os, formulations
from formulations.core import model
print(json.dumps({"cache_path": model.pairwise_sum._cache._cache_path, "numba": os.environ["NUMBA_CACHE_DIR"]}))
"""


@pytest.mark.parametrize("variable, folder", [(cache.ENV_VAR, "a-file/cache"), ("NUMBA_CACHE_DIR", "a-file/cache"),
                                              (cache.ENV_VAR, ".")], ids=["cache", "numba", "someone else's"])
def test_numba_never_writes_into_the_package_when_the_cache_cannot_be_written(tmp_path, variable, folder):
    """A cache folder that cannot be created (here: under a file) made numba fall back to the
    package's ``__pycache__``: the kernels go to a temporary folder instead, with one warning;
    so they do when the cache folder is someone else's (a folder of a user's files)."""
    (tmp_path / "a-file").write_text("x")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update({"PYTHONPATH": str(ROOT), variable: str(tmp_path / folder)})
    proc = subprocess.run([sys.executable, "-c", KERNEL_FOLDER], capture_output=True, text=True, env=env, check=True)
    where = json.loads(proc.stdout)
    kernel_folder = Path(where["cache_path"]).resolve()
    assert not any(kernel_folder.is_relative_to(p) for p in PACKAGES), kernel_folder
    assert kernel_folder.is_relative_to(Path(where["numba"]).resolve())
    assert proc.stderr.count("\n") == 1 and ("cannot be written" in proc.stderr or
                                              "not a uavfog cache folder" in proc.stderr), proc.stderr
    assert not Path(where["numba"]).exists()  # the temporary folder went with the process


def test_numba_uses_the_marked_part_of_a_writable_cache(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update({"PYTHONPATH": str(ROOT), cache.ENV_VAR: str(tmp_path)})
    proc = subprocess.run([sys.executable, "-c", KERNEL_FOLDER], capture_output=True, text=True, env=env, check=True)
    assert json.loads(proc.stdout)["numba"] == str(tmp_path / cache.NUMBA_PART) and proc.stderr == ""
    assert cache.is_part(tmp_path / cache.NUMBA_PART)


# ---------------------------------------------------------------------------------------
# Entries and their digest
# ---------------------------------------------------------------------------------------


def _arrays():
    return {"indptr": np.array([0, 2, 3], dtype=np.int64), "indices": np.array([1, 0, 0], dtype=np.int64),
            "field": np.linspace(0.0, 1.0, 6).reshape(2, 3)}


def _rewrite(path: Path, **changes) -> None:
    """Rewrite an entry with some arrays changed and the rest, its digest included, kept."""
    with np.load(path) as stored:
        arrays = {name: stored[name] for name in stored.files}
    arrays.update(changes)
    for name in [n for n, v in changes.items() if v is None]:
        del arrays[name]
    np.savez(path, **arrays)


@pytest.fixture
def tables(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    cache.put("tables", "key", _arrays())
    return tmp_path / "tables" / "key.npz"


def test_an_entry_comes_back_as_it_was_put(tables):
    got = cache.get("tables", "key", ("field", "indptr"))
    assert list(got) == ["field", "indptr"]
    for name, arr in got.items():
        np.testing.assert_array_equal(arr, _arrays()[name])
        assert arr.dtype == _arrays()[name].dtype


@pytest.mark.parametrize("change", [
    {"indices": np.array([1, 0, 1], dtype=np.int64)},             # one edge changed
    {"indices": np.array([], dtype=np.int64), "indptr": np.zeros(3, dtype=np.int64)},  # emptied
    {"field": np.linspace(0.0, 1.0, 6).reshape(3, 2)},            # same bytes, another shape
    {"field": np.linspace(0.0, 1.0, 6).astype(np.float32).reshape(2, 3)},  # another dtype
    {"field": None},                                              # an array dropped
    {"extra": np.zeros(1)},                                       # an array added
    {cache.DIGEST: None},                                         # no digest
], ids=["edited", "emptied", "reshaped", "retyped", "dropped", "added", "undigested"])
def test_an_entry_whose_arrays_do_not_match_its_digest_is_not_returned(tables, change):
    _rewrite(tables, **change)
    assert cache.get("tables", "key", ("indptr",)) is None


def test_an_entry_copied_under_another_key_is_not_returned(tables):
    (tables.parent / "other.npz").write_bytes(tables.read_bytes())
    assert cache.get("tables", "other", ("indptr",)) is None


def test_a_missing_array_name_or_entry_is_none_and_reserved_names_are_refused(tables):
    assert cache.get("tables", "key", ("nosuch",)) is None
    assert cache.get("tables", "nosuch", ("indptr",)) is None
    with pytest.raises(ValueError, match="reserved"):
        cache.put("tables", "key", {cache.DIGEST: np.zeros(1)})


def test_a_part_that_cannot_be_written_leaves_no_entry(tmp_path, monkeypatch):
    (tmp_path / "a-file").write_text("x")
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "a-file"))
    cache.put("tables", "key", _arrays())
    assert cache.get("tables", "key", ("indptr",)) is None

