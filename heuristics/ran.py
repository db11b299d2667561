"""Deprecated alias of :mod:`heuristics.assignment.ran` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "heuristics.assignment.ran")
