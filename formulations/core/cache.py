"""Where uavfog keeps what it computes at run time and may reuse later (docs/interface.md).

Nothing the program writes at run time lands inside the installed package: compiled
kernels (numba's cache) and per-map tables go under one user cache folder,
``$UAVFOG_CACHE_DIR`` if set, else the platform's user cache folder for ``uavfog``
(platformdirs: ``~/.cache/uavfog`` on Linux).
"""

from __future__ import annotations

import os
from pathlib import Path

import platformdirs

ENV_VAR = "UAVFOG_CACHE_DIR"


def user_cache_dir(*parts: str) -> Path:
    """The cache folder ``ROOT/parts...``, created if missing (ROOT: ``$UAVFOG_CACHE_DIR`` or
    the platform's user cache folder)."""
    root = os.environ.get(ENV_VAR) or platformdirs.user_cache_dir("uavfog", appauthor=False)
    path = Path(root, *parts)
    path.mkdir(parents=True, exist_ok=True)
    return path
