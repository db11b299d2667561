"""Where uavfog keeps what it computes at run time and may reuse later (docs/interface.md
section 10, "The user cache").

Nothing the program writes at run time lands inside the installed package: compiled
kernels (numba's cache) and per-map tables go under one user cache folder, ROOT =
``$UAVFOG_CACHE_DIR`` if set, else the platform's user cache folder for ``uavfog``
(platformdirs: ``~/.cache/uavfog`` on Linux).

Parts. ROOT is uavfog's when it carries uavfog's ``CACHEDIR.TAG`` (the cache-directory tag
standard, naming uavfog; backup tools skip such folders). uavfog marks ROOT when it creates
it, finds it empty or finds in it nothing but its own parts (``KNOWN_PARTS``); a folder
holding anything else is someone else's (``$UAVFOG_CACHE_DIR`` naming a folder of notes,
or ``.``): uavfog writes nothing into it. Inside its ROOT uavfog writes only into its
*parts*, sub-folders it creates through ``user_cache_dir`` and marks the same way.
``clear_cache`` empties only those marked parts, never a file or folder uavfog did not
create, and refuses a ROOT that is not uavfog's.

numba. ``use_user_numba_cache`` (run when ``formulations`` is imported, before any of our
modules compiles a kernel) points numba's on-disk cache at the part ``ROOT/numba``, or at
the user's own ``NUMBA_CACHE_DIR``. A folder numba could not write would make numba fall
back to the package's ``__pycache__``; when that folder cannot be written, or ROOT is not
uavfog's, the kernels go to a temporary folder of this process instead (removed when it
exits), with one warning.

Entries. Per-map tables are ``.npz`` entries named by the SHA-256 of what they were computed
from (``content_key``), written atomically with a SHA-256 digest of their arrays
(``put``); ``get`` returns them only when the digest matches, so a truncated, edited or
swapped entry is rebuilt by the caller instead of trusted.

Locks. ``cache --warm`` holds a shared lock on ROOT while it compiles (``warming``) and
``clear_cache`` an exclusive one: a clear while a warm-up runs is refused instead of
removing the files the warm-up is writing.

``kernels_cached`` tells whether kernels are compiled already: a planner under a short time
limit refuses up front when compiling them would not fit.
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import os
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from formulations.core.deadline import OutOfTime
from formulations.core.errors import InputError
from formulations.core.log import get_logger

log = get_logger(__name__)

ENV_VAR = "UAVFOG_CACHE_DIR"
#: The file that marks ROOT and each part as uavfog's (https://bford.info/cachedir/: backup tools skip it).
MARKER = "CACHEDIR.TAG"
MARKER_TEXT = ("Signature: 8a477f597d28d172789f06886806bc55\n"
               "# This folder is a cache written by uavfog; `uavfog cache --clear` empties it.\n")
#: The lock file in ROOT (never removed: every process must lock the same file).
LOCK_FILE = ".uavfog-cache.lock"
NUMBA_PART = "numba"
#: The parts uavfog itself writes (an unmarked ROOT holding only these is taken as uavfog's).
KNOWN_PARTS = (NUMBA_PART, "euclid")
#: The key of an entry's digest among its arrays (``put``, ``get``).
DIGEST = "__digest__"


def cache_root() -> Path:
    """ROOT: ``$UAVFOG_CACHE_DIR`` or the platform's user cache folder for uavfog (not created)."""
    folder = os.environ.get(ENV_VAR)
    if not folder:
        import platformdirs

        folder = platformdirs.user_cache_dir("uavfog", appauthor=False)
    return Path(folder)


class NotACacheFolder(OSError):
    """ROOT is not uavfog's (module doc "Parts"): nothing is written into it."""


def own_root() -> Path:
    """ROOT, marked as uavfog's first when uavfog may take it (it is missing, empty, or holds
    only folders named as uavfog's parts, which stay unmarked: uavfog uses them but never
    clears what it did not create); ``NotACacheFolder`` when it is someone else's folder,
    OSError when it cannot be created or marked."""
    root = cache_root()
    if is_marked(root):
        return root
    root.mkdir(parents=True, exist_ok=True)
    entries = list(root.iterdir())
    if any(not _uavfogs_name(p) for p in entries):
        raise NotACacheFolder(f"{root} is not a uavfog cache folder (it holds files uavfog did not write)")
    (root / MARKER).write_text(MARKER_TEXT)
    return root


def _uavfogs_name(path: Path) -> bool:
    """Whether ``path`` in an unmarked ROOT is one of the files and folders uavfog writes there."""
    return path.name in (MARKER, LOCK_FILE) or (path.name in KNOWN_PARTS and path.is_dir() and not path.is_symlink())


def user_cache_dir(part: str, *sub: str) -> Path:
    """The folder ``ROOT/part/sub...``, created if missing; a part folder created here
    carries uavfog's marker (module doc "Parts"). ``NotACacheFolder`` when ROOT is not
    uavfog's, OSError when it cannot be written."""
    folder = own_root() / part
    _make_part(folder)
    path = folder.joinpath(*sub)
    path.mkdir(parents=True, exist_ok=True)
    return path


def _make_part(folder: Path) -> None:
    """Create ``folder`` with uavfog's marker; a folder that exists already is left as it is
    (marked if uavfog made it, someone else's otherwise)."""
    try:
        folder.mkdir()
    except FileExistsError:
        return
    (folder / MARKER).write_text(MARKER_TEXT)


def is_marked(folder: Path) -> bool:
    """Whether ``folder`` carries uavfog's marker (ROOT may be a link to a folder)."""
    try:
        return folder.is_dir() and (folder / MARKER).read_text() == MARKER_TEXT
    except (OSError, UnicodeDecodeError):
        return False


def is_part(folder: Path) -> bool:
    """Whether ``folder`` is a part uavfog created: marked, and not a link (a link is never followed)."""
    return not folder.is_symlink() and is_marked(folder)


def use_user_numba_cache() -> None:
    """Point numba's cache (``cache=True`` kernels) at ``ROOT/numba``, or keep the user's
    ``NUMBA_CACHE_DIR``; when that folder cannot be written or ROOT is not uavfog's, at a
    temporary folder of this process, with one warning (module doc "numba": never the
    package's ``__pycache__``). numba reads the variable when it is imported and when
    ``reload_config`` runs (a kernel's cache location is fixed when it is decorated), so an
    already imported numba is told too. Child processes inherit the variable, so they
    share the folder."""
    folder, problem = os.environ.get("NUMBA_CACHE_DIR"), None
    if not folder:
        folder = str(cache_root() / NUMBA_PART)
        try:
            user_cache_dir(NUMBA_PART)
        except NotACacheFolder as exc:
            problem = str(exc)
        except OSError:
            pass
    if problem is None and not _writable(folder):
        problem = f"numba's cache folder {folder} cannot be written"
    if problem is not None:
        fallback = tempfile.mkdtemp(prefix="uavfog-numba-")
        atexit.register(shutil.rmtree, fallback, ignore_errors=True)
        log.warning("uavfog: warning: %s; compiled kernels go to %s, removed when this process ends "
                    "(set %s to a folder of uavfog's own)", problem, fallback, ENV_VAR)
        folder = fallback
    os.environ["NUMBA_CACHE_DIR"] = folder
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.reload_config()


def _writable(folder: str) -> bool:
    """numba's own test of a cache folder: it can be created and a file written in it."""
    try:
        os.makedirs(folder, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def content_key(*parts: bytes | str) -> str:
    """SHA-256 (hex) of the parts in order, each prefixed by its length (so no two part
    lists share a key): the name of a cache entry derived from what it was computed from."""
    digest = hashlib.sha256()
    for part in parts:
        data = part.encode() if isinstance(part, str) else bytes(part)
        digest.update(len(data).to_bytes(8, "little"))
        digest.update(data)
    return digest.hexdigest()


def arrays_digest(key: str, arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 of the entry ``key`` and its arrays: every name, dtype, shape and the bytes,
    in name order (``content_key``)."""
    parts = [key]
    for name in sorted(arrays):
        arr = np.ascontiguousarray(arrays[name])
        parts += [name, arr.dtype.str, repr(arr.shape), arr.tobytes()]
    return content_key(*parts)


def put(part: str, key: str, arrays: dict[str, np.ndarray]) -> None:
    """Write the entry ``key`` of ``part`` with its digest (``arrays_digest``), atomically
    (a temporary file in the same folder, then ``os.replace``), so a reader sees the old
    entry, the new one or none; a folder that cannot be written leaves the cache without
    it (the caller rebuilds next time). Array names must not start with ``__``."""
    if any(name.startswith("__") for name in arrays):
        raise ValueError(f"cache entry {key}: array names starting with '__' are reserved")
    tmp = None
    try:
        folder = user_cache_dir(part)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{key}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as out:
            np.savez(out, **arrays, **{DIGEST: np.array(arrays_digest(key, arrays))})
        os.replace(tmp, folder / f"{key}.npz")
    except OSError:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def get(part: str, key: str, names: tuple[str, ...]) -> dict[str, np.ndarray] | None:
    """The arrays ``names`` of the entry ``key`` of ``part``, or None when the entry is
    missing, unreadable, lacks one of them or its digest does not match its arrays (the
    caller then rebuilds it and ``put`` overwrites it)."""
    try:
        with np.load(cache_root() / part / f"{key}.npz", allow_pickle=False) as stored:
            arrays = {name: stored[name] for name in stored.files if name != DIGEST}
            digest = str(stored[DIGEST][()])
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None
    if digest != arrays_digest(key, arrays) or not set(names) <= set(arrays):
        return None
    return {name: arrays[name] for name in names}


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
    """The user cache folder and, per part uavfog created (module doc "Parts"), its number of
    files and their bytes (the marker not counted, links not followed); a missing folder
    counts as empty."""
    root = cache_root()
    return {"folder": str(root), "parts": {p.name: _size(p) for p in _parts(root)}}


def _parts(root: Path) -> list[Path]:
    """uavfog's parts in ``root``, by name."""
    if not is_marked(root):
        return []
    return sorted((p for p in root.iterdir() if is_part(p)), key=lambda p: p.name)


def _part_files(part: Path) -> list[Path]:
    """Every file (or link) under ``part`` but its marker, without following links."""
    files = []
    for folder, dirs, names in os.walk(part):
        files += [Path(folder, n) for n in names]
        files += [Path(folder, d) for d in dirs if Path(folder, d).is_symlink()]
    return [f for f in files if f != part / MARKER]


def _size(part: Path) -> dict:
    files = _part_files(part)
    return {"files": len(files), "bytes": sum(f.lstat().st_size for f in files)}


def clear_cache() -> int:
    """Empty every part uavfog created in the user cache folder (the parts and their markers
    stay; nothing else in the folder is touched); the number of files removed. Everything
    in them is rebuilt or recompiled when next needed. InputError (nothing removed) when
    the folder is not a folder, is not uavfog's (module doc "Parts") or is locked by a
    warm-up; InputError naming the file when one cannot be removed."""
    root = cache_root()
    if not os.path.lexists(root):
        return 0
    if not root.is_dir():
        raise InputError(f"{ENV_VAR}: the cache folder {root} is not a folder")
    try:
        root = own_root()
    except NotACacheFolder as exc:
        raise InputError(f"{exc}; nothing removed") from None
    except OSError as exc:
        raise InputError(f"{root}: cannot mark it as uavfog's cache folder: {exc.strerror or exc}") from None
    with _exclusive(root):
        return sum(_empty(part) for part in _parts(root))


def _empty(part: Path) -> int:
    """Remove everything in ``part`` but its marker (links removed, never followed)."""
    removed = len(_part_files(part))
    for path in sorted(part.iterdir()):
        if path.name == MARKER:
            continue
        try:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
        except OSError as exc:
            raise InputError(f"{path}: cannot remove it from the cache: {exc.strerror or exc}") from None
    return removed


@contextlib.contextmanager
def _exclusive(root: Path):
    """The exclusive lock of ``root`` (module doc "Locks"), or InputError when a warm-up holds it."""
    import fasteners

    lock = fasteners.InterProcessReaderWriterLock(str(root / LOCK_FILE))
    try:
        acquired = lock.acquire_write_lock(blocking=False)
    except OSError as exc:
        raise InputError(f"{root}: cannot lock the cache folder: {exc.strerror or exc}") from None
    if not acquired:
        raise InputError(f"{root}: the cache is in use by `uavfog cache --warm` in another process; "
                         "clear it when that ends")
    try:
        yield
    finally:
        lock.release_write_lock()


@contextlib.contextmanager
def warming():
    """The shared lock of the user cache folder while kernels compile into it (module doc
    "Locks"); a folder that is not uavfog's (nothing is written into it) or cannot hold the
    lock file is used without it."""
    import fasteners

    lock = fasteners.InterProcessReaderWriterLock(str(cache_root() / LOCK_FILE))
    try:
        acquired = is_marked(cache_root()) and lock.acquire_read_lock()
    except OSError:
        acquired = False
    try:
        yield
    finally:
        if acquired:
            lock.release_read_lock()
