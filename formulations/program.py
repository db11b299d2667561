"""Deprecated alias of :mod:`formulations.assignment.program` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.assignment.program")
