"""Deprecated alias of :mod:`formulations.core.feasibility` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.core.feasibility")
