"""Deprecated alias of :mod:`heuristics.assignment.swarm` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "heuristics.assignment.swarm")
