"""Deprecated alias of :mod:`heuristics.assignment.ga` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "heuristics.assignment.ga")
