"""uavfog's version, kept in one place: ``pyproject.toml`` (docs/interface.md "Install").

Running from a source tree (a clone, or an editable install pointing at one) the version is
the ``pyproject.toml`` next to the packages, so it cannot go stale when that file changes
without a reinstall; otherwise it is the installed distribution's metadata, which the same
``pyproject.toml`` wrote at install time. This module imports nothing of uavfog's; `uavfog.__version__` and `python -m compare --version` read it.
"""

from __future__ import annotations

import importlib.metadata
import tomllib
from pathlib import Path

DISTRIBUTION = "uavfog"
PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def version() -> str:
    """The version string (``0+unknown`` when neither source applies)."""
    return _source_tree_version() or _installed_version() or "0+unknown"


def _source_tree_version() -> str | None:
    try:
        project = tomllib.loads(PYPROJECT.read_text(encoding="utf-8")).get("project", {})
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return None
    return project.get("version") if project.get("name") == DISTRIBUTION else None


def _installed_version() -> str | None:
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        return None
