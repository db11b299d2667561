"""The one registry of method names -> modules (INTERFACE.md "Python API").

Every assignment module has ``solve(scenario, *, at, settings, rng, callback)``; every
planner module has ``plan(grid, start, goal, *, settings, rng)``. The CLI, the mission
combinations and the sweeps resolve names here, so the tables cannot drift apart.
"""

from __future__ import annotations

import importlib

from formulations.errors import InputError

ASSIGNMENT = {
    "ran": "heuristics.ran",
    "ga": "heuristics.ga",
    "pso": "heuristics.pso",
    "ca": "heuristics.ca",
    "relax": "formulations.relax",
    "exact": "formulations.exact",
    "nlp": "formulations.nlp",
    "best": "formulations.best",
}

PLANNERS = {
    "aco": "heuristics.aco",
    "exact": "formulations.paths_exact",
    "ompl": "formulations.paths_ompl",
    "euclid": "formulations.paths_euclid",
}


def load(table: dict, name: str, option: str):
    """The module registered as ``name`` in ``table``; ``InputError`` naming ``option`` if unknown."""
    if name not in table:
        raise InputError(f"{option}: unknown choice {name!r} (expected one of {', '.join(table)})")
    try:
        return importlib.import_module(table[name])
    except ModuleNotFoundError as exc:
        if exc.name == table[name]:
            raise InputError(f"{option}: {name!r} is not available in this build") from None
        raise
