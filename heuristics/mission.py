"""Deprecated alias of :mod:`formulations.mission.run` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.mission.run")
