"""Deprecated alias of :mod:`formulations.core.grid` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.core.grid")
