"""A fleet's scenario (docs/model.md section 12): the starts, the file format and its checks."""

import json

import numpy as np
import pytest

from compare.testing import make_scenario
from formulations.core import scenario as sc
from formulations.core.errors import InputError
from formulations.core.model import Scenario


@pytest.mark.parametrize("seed", range(4))
def test_extra_starts_leave_the_seeds_world_unchanged_and_are_nested(seed):
    one = make_scenario("paper", seed)
    fleets = {U: make_scenario("paper", seed, n_uav=U) for U in (2, 3, 5)}
    for U, fleet in fleets.items():
        assert fleet.uav_starts.shape == (U, 2)
        assert np.array_equal(fleet.uav_starts[0], one.uav_start) and np.array_equal(fleet.uav_start, one.uav_start)
        for name in ("mds", "task_md", "s", "o", "c"):
            assert np.array_equal(getattr(fleet, name), getattr(one, name))
        assert np.array_equal(fleet.grid.blocked, one.grid.blocked) and fleet.params.eps == one.params.eps
        assert np.all((fleet.uav_starts >= 0) & (fleet.uav_starts <= fleet.params.S / 2))
        assert np.all(fleet.grid.is_free(fleet.grid.cell_of(fleet.uav_starts)))
    assert np.array_equal(fleets[5].uav_starts[:3], fleets[3].uav_starts)
    assert np.array_equal(fleets[3].uav_starts[:2], fleets[2].uav_starts)
    assert len(np.unique(fleets[5].uav_starts, axis=0)) == 5


def test_extra_starts_come_from_a_stream_of_their_own():
    """The extra starts depend on the seed and the obstacle grid only: changing K, lam or
    the MD layout (every later draw of the scenario's stream) does not move them."""
    base = make_scenario("paper", 7, n_uav=4)
    for changes in ({"K": 20}, {"lam": 2.0}, {"md_layout": "clustered"}):
        other = make_scenario("paper", 7, n_uav=4, **changes)
        assert np.array_equal(other.grid.blocked, base.grid.blocked)
        assert np.array_equal(other.uav_starts, base.uav_starts)
    assert not np.array_equal(make_scenario("paper", 8, n_uav=4).uav_starts[1:], base.uav_starts[1:])


def test_one_uav_file_has_neither_fleet_key_and_a_fleet_round_trips(tmp_path):
    one = json.loads(sc.dumps(make_scenario("paper", 2)))
    assert list(one) == ["format", "preset", "seed", "params", "obstacles", "mds", "uav_start", "tasks"]
    assert "n_uav" not in one["params"]
    fleet = make_scenario("paper", 2, n_uav=3)
    obj = json.loads(sc.dumps(fleet))
    assert obj["params"]["n_uav"] == 3 and obj["uav_starts"] == fleet.uav_starts.tolist()
    sc.save(fleet, tmp_path / "f.json")
    back = sc.load(tmp_path / "f.json")
    assert sc.dumps(back) == sc.dumps(fleet) and np.array_equal(back.uav_starts, fleet.uav_starts)
    assert sc.dumps(make_scenario("paper", 2, n_uav=3)) == sc.dumps(fleet)


def _fleet_object():
    return json.loads(sc.dumps(make_scenario("small", 1, n_uav=3)))


@pytest.mark.parametrize("change, message", [
    (lambda o: o.pop("uav_starts"), "uav_starts: missing field (params.n_uav = 3 needs 3 starts)"),
    (lambda o: o["uav_starts"].pop(), "uav_starts: 2 starts listed but params.n_uav = 3"),
    (lambda o: o["uav_starts"][0].__setitem__(0, 1.5), "uav_starts[0]: "),
    (lambda o: o["uav_starts"][2].__setitem__(1, -1.0), "uav_starts[2]: point"),
    (lambda o: o["params"].__setitem__("n_uav", 17), "params.n_uav: must be an integer in [1, 16], got 17"),
    (lambda o: o["params"].__setitem__("n_uav", 0), "params.n_uav: must be an integer in [1, 16], got 0"),
    (lambda o: o["params"].__setitem__("n_uav", 2.0), "params.n_uav: must be an integer, got 2.0"),
])
def test_malformed_fleet_files_are_refused_naming_the_field(change, message):
    obj = _fleet_object()
    change(obj)
    with pytest.raises(InputError, match="^" + message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        sc.from_json_dict(obj)


def test_a_start_in_an_obstacle_is_refused():
    obj = _fleet_object()
    col, row = obj["obstacles"][0]
    a = obj["params"]["S"] / obj["params"]["G"]
    obj["uav_starts"][1] = [(col + 0.5) * a, (row + 0.5) * a]
    with pytest.raises(InputError, match=r"^uav_starts\[1\]: point .* lies in an obstacle cell"):
        sc.from_json_dict(obj)


def test_scenario_checks_its_starts_against_n_uav():
    scen = make_scenario("small", 0, n_uav=2)
    with pytest.raises(ValueError, match="uav_starts must be 2 points"):
        Scenario(params=scen.params, grid=scen.grid, mds=scen.mds, uav_start=scen.uav_start, task_md=scen.task_md,
                 s=scen.s, o=scen.o, c=scen.c)
    with pytest.raises(ValueError, match="the first uav_start"):
        Scenario(params=scen.params, grid=scen.grid, mds=scen.mds, uav_start=scen.uav_start, task_md=scen.task_md,
                 s=scen.s, o=scen.o, c=scen.c, uav_starts=scen.uav_starts[::-1])


@pytest.mark.parametrize("method", ["ca", "aco", "ours"])
def test_a_path_mission_refuses_a_fleet(method):
    from formulations.mission.request import resolve_mission

    with pytest.raises(InputError, match=r"^params.n_uav: a fleet of 2 flies --stop global, kmeans, stay"):
        resolve_mission(make_scenario("small", 0, n_uav=2), method, seed=0)
