"""Deprecated alias of :mod:`heuristics.paths.aco` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "heuristics.paths.aco")
