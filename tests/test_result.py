"""The result protocol (formulations.core.result.Result): one status list, a message in
words, one to_json; every result class of the project follows it."""

import json

import numpy as np
import pytest

from formulations.core.grid import Grid
from formulations.core.result import STATUS_MEANINGS, STATUSES, Result, SolveResult
from formulations.core.termination import Termination
from formulations.paths.graph import PathResult
from heuristics.paths import ompl


def test_every_status_has_a_meaning_and_an_unknown_one_is_refused():
    assert set(STATUSES) == set(STATUS_MEANINGS) and all(STATUS_MEANINGS[s] for s in STATUSES)
    with pytest.raises(ValueError, match="unknown status 'done'"):
        SolveResult(method="x", status="done", objective=None)
    with pytest.raises(ValueError, match="unknown status 'iteration_cap'"):
        PathResult(planner="p", status="iteration_cap", R=None, length=None, turns=None, path=np.zeros((0, 2)),
                   lower_bound=None, solve_time_s=0.0)


@pytest.mark.parametrize("cls", [SolveResult, PathResult])
def test_result_classes_share_the_base(cls):
    assert issubclass(cls, Result)
    assert {"status", "message"} <= set(cls.JSON_FIELDS)


def test_message_defaults_to_the_status_meaning_and_keeps_a_given_one():
    res = SolveResult(method="x", status="bound", objective=None)
    assert res.message == STATUS_MEANINGS["bound"] and res.to_json()["message"] == res.message
    res = SolveResult(method="x", status="error", objective=None, message="solver crashed: code 7")
    assert res.to_json()["message"] == "solver crashed: code 7"


def test_to_json_is_plain_json_with_null_for_non_finite_numbers():
    res = SolveResult(method="x", status="feasible", objective=np.float64(np.inf), history=(np.inf, 2.0),
                      iterations=np.int64(3), solve_time_s=0.5, seed=1)
    obj = res.to_json()
    assert json.loads(json.dumps(obj, allow_nan=False)) == obj
    assert obj["objective"] is None and obj["history"] == [None, 2.0] and obj["iterations"] == 3
    path = PathResult(planner="p", status="feasible", R=1.0, length=1.0, turns=np.int64(0), path=[[0, 0], [1, 0]],
                      lower_bound=None, solve_time_s=0.0)
    obj = path.to_json()
    assert obj["path"] == [[0.0, 0.0], [1.0, 0.0]] and all(isinstance(v, float) for v in obj["path"][0])
    assert json.loads(json.dumps(obj, allow_nan=False)) == obj


def test_ompl_without_a_path_reports_a_listed_status():
    """Three walls and a budget of one termination check: no path, and the status OMPL
    gives for it ("iteration_limit") is one of STATUSES (it was outside the list)."""
    blocked = np.zeros((40, 40), dtype=bool)
    blocked[10, 1:] = blocked[20, :39] = blocked[30, 1:] = True
    res = ompl.plan(Grid(blocked, cell=1.0), (0, 0), (39, 39), settings=ompl.OmplSettings(termination=Termination(max_iterations=1)), rng=1)
    assert res.path.shape == (0, 2) and res.status == "iteration_limit" and res.status in STATUSES
    assert res.to_json()["message"] == STATUS_MEANINGS["iteration_limit"]


def _all_result_classes() -> set[type]:
    """Every Result subclass the library defines (after importing the modules that hold them)."""
    import formulations.mission.fleet_missions  # noqa: F401
    import formulations.mission.global_stop  # noqa: F401
    import formulations.mission.run  # noqa: F401

    found, todo = set(), [Result]
    while todo:
        for sub in todo.pop().__subclasses__():
            if sub.__module__.split(".")[0] in ("formulations", "heuristics", "compare", "uavfog"):
                found.add(sub)
            todo.append(sub)
    return found


@pytest.fixture(scope="module")
def one_of_each():
    """A real result of every class: a solve, a plan, a path mission (and its stop), a global
    one, a stream, and a fleet's k-means and global placements."""
    import uavfog
    from compare.testing import make_scenario

    scen = make_scenario("small", seed=3)
    fleet = make_scenario("small", seed=3, S=400.0, G=4, N_o_min=2, N_o_max=2, n_uav=2)
    tdo = uavfog.mission(scen, "tdo", seed=1)
    return [uavfog.solve(scen, "ca", seed=1), uavfog.plan(scen, "exact"), tdo, tdo.stop_result,
            uavfog.mission(scen, "global", assign="ca", seed=1),
            uavfog.stream(scen, epochs=2, policy="stay", assign="ca", seed=1),
            uavfog.mission(fleet, "kmeans", assign="ca", seed=1), uavfog.mission(fleet, "global", assign="ca", seed=1)]


def test_every_json_key_is_an_attribute_with_the_same_value(one_of_each):
    """``uavfog.mission(scen, "tdo").t_stop`` was an AttributeError although the JSON has
    ``t_stop`` (and ``stop`` was the search's result, not the stop position): every key of
    every result class's JSON is an attribute whose value is the JSON's."""
    from formulations.core.result import json_value

    assert {type(r) for r in one_of_each} == _all_result_classes()  # a new class must be added above
    for result in one_of_each:
        for key, value in result.to_json().items():
            assert hasattr(result, key), (type(result).__name__, key)
            assert json_value(getattr(result, key)) == value, (type(result).__name__, key)


def test_a_json_key_that_would_hide_another_attribute_is_refused():
    from dataclasses import dataclass

    with pytest.raises(TypeError, match="the key 'objective' names 'lower_bound'"):
        @dataclass(frozen=True, kw_only=True, eq=False)
        class Clash(Result):  # noqa: F841
            objective: float = 0.0
            lower_bound: float = 0.0
            JSON_FIELDS = ("status", ("objective", "lower_bound"))
