"""Deprecated alias of :mod:`formulations.paths.exact` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.paths.exact")
