"""Deprecated alias of :mod:`formulations.core.scenario` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.core.scenario")
