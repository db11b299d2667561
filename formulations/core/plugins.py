"""Entry points of installed packages, loaded so that a broken one cannot take uavfog down
(docs/plugins.md "Broken entry points").

``load_entry_points(group, take)`` calls ``take(entry_point)`` for every entry point of
``group``; one that raises (its import fails, it names the wrong kind of object, a factory
raises) is one ``PluginWarning`` naming the distribution and the entry point, is skipped,
and its reason is returned, so that only what asks for it fails later. The registry of
methods (``uavfog.methods``) and the link models (``uavfog.link_models``) both load theirs
this way.
"""

from __future__ import annotations

import importlib.metadata
import warnings
from typing import Callable


class PluginWarning(UserWarning):
    """A broken entry point: skipped, everything else still works."""


def load_entry_points(group: str, take: Callable) -> dict[tuple[str, str], str]:
    """``take(ep)`` for each entry point of ``group``; ``{(distribution, name): reason}`` of
    the ones that raised, each also warned about once."""
    broken = {}
    for ep in importlib.metadata.entry_points(group=group):
        dist = getattr(getattr(ep, "dist", None), "name", None) or "unknown distribution"
        try:
            take(ep)
        except Exception as exc:  # noqa: BLE001 -- a broken plug-in must not take the CLI down
            reason = " ".join(f"{type(exc).__name__}: {exc}".split())
            broken[(dist, ep.name)] = reason
            warnings.warn(f"plug-in {dist!r}, entry point {ep.name!r} ({ep.value}) of {group} skipped: {reason}",
                          PluginWarning, stacklevel=3)
    return broken
