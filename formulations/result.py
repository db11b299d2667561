"""Deprecated alias of :mod:`formulations.core.result` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.core.result")
