"""Deprecated alias of :mod:`formulations.mission.tdo` (kept for one release; docs/interface.md)."""

from formulations.core._alias import alias

alias(__name__, "formulations.mission.tdo")
