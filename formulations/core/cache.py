"""Where uavfog keeps what it computes at run time and may reuse later (docs/interface.md).

Nothing the program writes at run time lands inside the installed package: compiled
kernels (numba's cache) and per-map tables go under one user cache folder,
``$UAVFOG_CACHE_DIR`` if set, else the platform's user cache folder for ``uavfog``
(platformdirs: ``~/.cache/uavfog`` on Linux). numba's on-disk cache goes to
``ROOT/numba`` unless ``NUMBA_CACHE_DIR`` is set (``use_user_numba_cache``, called when
``formulations`` is imported, before any of our modules compiles a kernel).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import platformdirs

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
