"""Deprecated alias of :mod:`formulations.assignment.percell` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.assignment.percell")
