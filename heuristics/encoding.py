"""Deprecated alias of :mod:`heuristics.assignment.encoding` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "heuristics.assignment.encoding")
