"""Old module paths kept as aliases for one release (docs/interface.md "Python API")."""

from __future__ import annotations

import importlib
import sys
import warnings


def alias(old: str, new: str) -> None:
    """Make ``import old`` return module ``new`` itself (same object, same names), with a
    ``DeprecationWarning`` naming the new path."""
    warnings.warn(f"{old} is deprecated: import {new}", DeprecationWarning, stacklevel=3)
    sys.modules[old] = importlib.import_module(new)
