"""A fleet through the command line and the Python API (docs/interface.md), the ``fleet``
capability of a plug-in (docs/plugins.md), and what refuses a fleet with one line."""

import json

import numpy as np
import pytest

import uavfog
from compare.cli import main
from compare.testing import make_scenario
from formulations import registry
from formulations.core.errors import InputError
from formulations.core.scenario import load, save
from formulations.registry import MethodSpec


def _write_fleet(path):
    return main(["scenario", "--preset", "small", "--seed", "4", "--set", "n_uav=3", "--set", "lam=2.0", "--out", str(path),
                 "--json"])


@pytest.fixture
def fleet_file(tmp_path, capsys):
    path = tmp_path / "fleet.json"
    assert _write_fleet(path) == 0
    capsys.readouterr()
    return path


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def test_scenario_set_n_uav_writes_a_fleet(tmp_path, capsys):
    path = tmp_path / "f.json"
    assert _write_fleet(path) == 0
    assert _json(capsys)["n_uav"] == 3
    obj = json.loads(path.read_text())
    assert obj["params"]["n_uav"] == 3 and len(obj["uav_starts"]) == 3 and obj["uav_starts"][0] == obj["uav_start"]


def test_solve_and_evaluate_take_one_position_per_uav_and_report_each_uavs_budgets(fleet_file, tmp_path, capsys):
    scen = load(fleet_file)
    points = [tuple(q) for q in scen.mds[:3].tolist()]  # free cells: over the three MDs
    at = [a for q in points for a in ("--at", f"{q[0]!r},{q[1]!r}")]
    assert main(["solve", str(fleet_file), "--method", "ca", "--seed", "3", *at, "--json"]) == 0
    result = _json(capsys)
    decision = result["decision"]
    assert len(decision["uav"]) == len(decision["site"]) and set(decision["uav"]) <= {0, 1, 2}
    assert len(result["channels_used"]) == len(result["cpu_used"]) == 3
    for u in range(3):
        off = [k for k, (s, v) in enumerate(zip(decision["site"], decision["uav"])) if s != "MD" and v == u]
        assert result["channels_used"][u] == pytest.approx(sum(decision["channels"][k] for k in off), rel=1e-12)
    api = uavfog.solve(scen, "ca", seed=3, at=points).to_json()
    assert {k: v for k, v in api.items() if k != "solve_time_s"} == {k: v for k, v in result.items() if k != "solve_time_s"}
    answer = tmp_path / "answer.json"
    answer.write_text(json.dumps(result))
    assert main(["evaluate", str(fleet_file), str(answer), *at, "--json"]) == 0
    ev = _json(capsys)
    assert ev["objective"] == pytest.approx(result["objective"], rel=1e-12) and ev["feasible"]
    assert ev["channels_used"] == pytest.approx(result["channels_used"], rel=1e-12)
    assert [t["uav"] for t in ev["per_task"]] == decision["uav"]
    moved = main(["evaluate", str(fleet_file), str(answer), "--json"])  # at the starts: another value
    assert moved == 0 and _json(capsys)["objective"] != ev["objective"]


@pytest.mark.parametrize("command", ["solve", "evaluate"])
@pytest.mark.parametrize("count", [1, 2, 4])
def test_a_position_count_other_than_n_uav_exits_2_naming_it(fleet_file, tmp_path, capsys, command, count):
    answer = tmp_path / "a.json"
    answer.write_text(json.dumps(uavfog.solve(fleet_file, "ran", seed=0).to_json()))
    extra = ["--method", "ran"] if command == "solve" else [str(answer)]
    at = [a for k in range(count) for a in ("--at", f"{300 + k},400")]
    assert main([command, str(fleet_file), *extra, *at]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"uavfog: error: --at: {count} position{'s' if count > 1 else ''} given, the scenario has n_uav = 3 "
                   "UAVs: give one (x, y) position per UAV")


def test_the_api_names_a_bad_fleet_position(fleet_file):
    with pytest.raises(InputError, match=r"^at: 1 position given, the scenario has n_uav = 3"):
        uavfog.solve(fleet_file, "ran", at=(300, 400))
    with pytest.raises(InputError, match=r"^at \(UAV 1\): point \[30000.0, 400.0\] outside the area"):
        uavfog.evaluate(fleet_file, uavfog.solve(fleet_file, "ran", seed=0), at=[(300, 400), (30000, 400), (900, 1100)])


def test_one_uav_takes_a_single_point_or_a_list_of_one():
    scen = make_scenario("small", 1)
    q = tuple(scen.mds[0].tolist())
    a = uavfog.solve(scen, "ran", seed=1, at=q)
    b = uavfog.solve(scen, "ran", seed=1, at=[q])
    assert a.objective == b.objective and a.at == b.at == q
    assert a.channels_used is not None and len(a.channels_used) == 1


def _one_uav_spec(capabilities=()):
    return MethodSpec(name="toy_one_uav", kind="assignment", module="tests.toy_method", settings="ToySettings",
                      capabilities=frozenset(capabilities))


@pytest.fixture
def toy():
    registry.register(_one_uav_spec(), replace_existing=True)
    yield
    registry.unregister("assignment", "toy_one_uav")


def test_a_one_uav_plug_in_is_refused_on_a_fleet_with_one_line(toy, fleet_file, capsys, monkeypatch):
    import tests.toy_method as module

    calls = []
    original = module.solve
    monkeypatch.setattr(module, "solve", lambda *a, **k: calls.append(1) or original(*a, **k))
    assert main(["solve", str(fleet_file), "--method", "toy_one_uav"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["uavfog: error: method 'toy_one_uav' serves one UAV (its spec does not declare the capability 'fleet'); "
                   "the scenario has a fleet of n_uav = 3 UAVs"]
    assert calls == [], "the method never ran on the fleet"
    one = tmp_scenario(fleet_file.parent)
    assert main(["solve", str(one), "--method", "toy_one_uav", "--json"]) == 0 and calls == [1]


def tmp_scenario(folder):
    path = folder / "one.json"
    save(make_scenario("small", 4), path)
    return path


def test_a_plug_in_that_declares_fleet_runs_on_a_fleet_and_passes_the_gate(fleet_file):
    registry.register(_one_uav_spec({"fleet"}), replace_existing=True)
    try:
        result = uavfog.solve(fleet_file, "toy_one_uav")
    finally:
        registry.unregister("assignment", "toy_one_uav")
    assert result.status == "feasible" and np.all(result.decision.uav == 0)


def test_every_built_in_assignment_method_declares_fleet():
    assert set(registry.names("assignment", capability="fleet")) == {"ran", "ga", "pso", "ca", "relax", "exact", "nlp",
                                                                      "best"}


def test_path_missions_and_environments_refuse_a_fleet(fleet_file, capsys):
    assert main(["mission", str(fleet_file), "--method", "ours"]) == 2
    assert "params.n_uav: a fleet of 3 flies --stop global, kmeans, stay" in capsys.readouterr().err
    from uavfog.envs.stop import StopEnv

    with pytest.raises(InputError, match=r"^params.n_uav: this environment flies one UAV, the scenario has a fleet of 2 \(uavfog/Fleet-v0"):
        StopEnv(overrides={"n_uav": 2}).reset(seed=0)
