"""Deprecated alias of :mod:`formulations.paths.euclid` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.paths.euclid")
