"""The old module paths stay importable for one release, as the same module objects
(docs/interface.md "Python API"), and say where the module went."""

import importlib
import sys

import pytest

ALIASES = {
    "formulations.model": "formulations.core.model",
    "formulations.scenario": "formulations.core.scenario",
    "formulations.grid": "formulations.core.grid",
    "formulations.result": "formulations.core.result",
    "formulations.errors": "formulations.core.errors",
    "formulations.methods": "formulations.registry",
    "formulations.relax": "formulations.assignment.relax",
    "formulations.exact": "formulations.assignment.exact",
    "formulations.nlp": "formulations.assignment.nlp",
    "formulations.best": "formulations.assignment.best",
    "formulations.percell": "formulations.assignment.percell",
    "formulations.program": "formulations.assignment.program",
    "formulations.paths_exact": "formulations.paths.exact",
    "formulations.paths_euclid": "formulations.paths.euclid",
    "formulations.paths_ompl": "heuristics.paths.ompl",
    "heuristics.common": "formulations.core.feasibility",
    "heuristics.tdo": "formulations.mission.tdo",
    "heuristics.mission": "formulations.mission.run",
    "heuristics.ran": "heuristics.assignment.ran",
    "heuristics.ga": "heuristics.assignment.ga",
    "heuristics.pso": "heuristics.assignment.pso",
    "heuristics.ca": "heuristics.assignment.ca",
    "heuristics.encoding": "heuristics.assignment.encoding",
    "heuristics.swarm": "heuristics.assignment.swarm",
    "heuristics.aco": "heuristics.paths.aco",
}


@pytest.mark.parametrize("old,new", sorted(ALIASES.items()))
def test_old_path_is_the_new_module(old, new, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning, match=f"import {new}"):
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)


def test_old_paths_package_still_exports_the_graph_names():
    from formulations.paths import PathResult, validate_endpoints
    from formulations.paths.graph import PathResult as P, validate_endpoints as v

    assert PathResult is P and validate_endpoints is v
