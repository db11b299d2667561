"""Deprecated alias of :mod:`heuristics.assignment.ca` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "heuristics.assignment.ca")
