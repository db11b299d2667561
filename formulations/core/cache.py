"""Where uavfog keeps what it computes at run time and may reuse later (docs/interface.md).

Nothing the program writes at run time lands inside the installed package: compiled
kernels (numba's cache) and per-map tables go under one user cache folder,
``$UAVFOG_CACHE_DIR`` if set, else the platform's user cache folder for ``uavfog``
(platformdirs: ``~/.cache/uavfog`` on Linux). numba's on-disk cache goes to
``ROOT/numba`` unless ``NUMBA_CACHE_DIR`` is set (``use_user_numba_cache``, called when
``formulations`` is imported, before any of our modules compiles a kernel). Per-map tables
are ``.npz`` files named by the SHA-256 of what they were computed from (``content_key``),
written atomically and ignored when unreadable (``load_arrays``, ``store_arrays``).
``kernels_cached`` tells whether kernels are compiled already: a planner under a short time
limit refuses up front when compiling them would not fit.
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import platformdirs

from formulations.core.deadline import OutOfTime

ENV_VAR = "UAVFOG_CACHE_DIR"


def cache_root() -> Path:
    """ROOT: ``$UAVFOG_CACHE_DIR`` or the platform's user cache folder for uavfog (not created)."""
    return Path(os.environ.get(ENV_VAR) or platformdirs.user_cache_dir("uavfog", appauthor=False))


def user_cache_dir(*parts: str) -> Path:
    """The cache folder ``ROOT/parts...``, created if missing."""
    path = cache_root().joinpath(*parts)
    path.mkdir(parents=True, exist_ok=True)
    return path


def use_user_numba_cache() -> None:
    """Point numba's cache (``cache=True`` kernels) at ``ROOT/numba`` unless the user set
    ``NUMBA_CACHE_DIR``; without this numba writes ``.nbi``/``.nbc`` files into the
    package's ``__pycache__`` folders. numba reads the variable when it is imported and
    when ``reload_config`` runs (a kernel's cache location is fixed when it is decorated),
    so an already imported numba is told too. The folder is not created here: numba
    creates it when it writes."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    os.environ["NUMBA_CACHE_DIR"] = str(cache_root() / "numba")
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.reload_config()


def content_key(*parts: bytes | str) -> str:
    """SHA-256 (hex) of the parts in order, each prefixed by its length (so no two part
    lists share a key): the name of a cache entry derived from what it was computed from."""
    digest = hashlib.sha256()
    for part in parts:
        data = part.encode() if isinstance(part, str) else bytes(part)
        digest.update(len(data).to_bytes(8, "little"))
        digest.update(data)
    return digest.hexdigest()


def load_arrays(folder: str, key: str, names: tuple[str, ...]) -> dict[str, np.ndarray] | None:
    """The arrays ``names`` of the entry ``key`` in ``user_cache_dir(folder)``, or None if the
    entry is missing, unreadable, corrupt or lacks one of them (the caller then rebuilds)."""
    try:
        path = user_cache_dir(folder) / f"{key}.npz"
        with np.load(path, allow_pickle=False) as stored:
            return {name: stored[name] for name in names}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def store_arrays(folder: str, key: str, arrays: dict[str, np.ndarray]) -> None:
    """Write the entry ``key`` atomically (a temporary file in the same folder, then
    ``os.replace``), so a reader sees the old entry, the new one or none; a folder that
    cannot be written leaves the cache empty (the tables are rebuilt next time)."""
    tmp = None
    try:
        folder_path = user_cache_dir(folder)
        fd, tmp = tempfile.mkstemp(dir=folder_path, prefix=f".{key}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as out:
            np.savez(out, **arrays)
        os.replace(tmp, folder_path / f"{key}.npz")
    except OSError:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def kernels_cached(*kernels) -> bool:
    """Whether every numba kernel (a ``cache=True`` dispatcher) is compiled in this process
    or has an entry for its current source in numba's disk cache. numba has no public call
    for the latter; its cache index is read through the dispatcher, and a numba whose cache
    cannot be read that way counts as cached (nothing is refused on a guess)."""
    for kernel in kernels:
        if kernel.signatures:
            continue
        try:
            index = kernel._cache._cache_file._load_index()
        except (AttributeError, OSError, ValueError, EOFError):
            continue
        if not index:
            return False
    return True


def refuse_unless_compiled(method: str, time_limit: float | None, compile_s: float, *kernels) -> None:
    """``OutOfTime`` naming ``method`` when ``time_limit`` is below ``compile_s`` (the kernels'
    cold compile time) and some kernel is not compiled yet (``kernels_cached``): compiling
    cannot be cut, so it would run past the limit. Nothing happens without a limit."""
    if time_limit is None or time_limit >= compile_s or kernels_cached(*kernels):
        return
    raise OutOfTime(f"{method}: --time-limit {time_limit:.3g} s cannot hold compiling its kernels, which are not "
                    f"cached yet (about {compile_s:g} s, once per install); run `uavfog cache --warm` first, "
                    "or give a limit of at least that")


def cache_contents() -> dict:
    """The user cache folder and, per subfolder (``numba``, the per-map tables), its number
    of files and their bytes; a missing folder counts as empty."""
    root = cache_root()
    parts = {}
    if root.is_dir():
        for folder in sorted(p for p in root.iterdir() if p.is_dir()):
            files = [f for f in folder.rglob("*") if f.is_file()]
            parts[folder.name] = {"files": len(files), "bytes": sum(f.stat().st_size for f in files)}
    return {"folder": str(root), "parts": parts}


def clear_cache() -> int:
    """Remove every file under the user cache folder (the folder itself stays); the number
    of files removed. Everything in it is rebuilt or recompiled when next needed."""
    root = cache_root()
    removed = 0
    if root.is_dir():
        for path in sorted(root.rglob("*"), key=lambda p: len(p.parts), reverse=True):
            if path.is_dir():
                path.rmdir()
            else:
                path.unlink()
                removed += 1
    return removed
