"""Adding a method is one module plus one registry line (docs/architecture.md): a toy
all-local method, registered here, runs through the CLI and through a sweep."""

import json

import pytest

from compare import sweep
from compare.cli import main
from formulations import registry
from formulations.core import scenario as sc

TOY = registry.MethodSpec(name="toy", kind="assignment", module="tests.toy_method", settings="ToySettings",
                          summary="everything local (test)")


def registered(spec):
    """Register ``spec`` for one test, then remove it."""
    registry.register(spec)
    try:
        yield spec
    finally:
        registry.unregister(spec.kind, spec.name)
    assert spec.name not in registry.names(spec.kind)


@pytest.fixture
def toy():
    yield from registered(TOY)


def all_local_cost(scen, f):
    """docs/model.md section 4, MD row, summed by hand: ``sum c/f + eps kappa_M c f^2``."""
    p = scen.params
    return sum(c / f + p.eps * p.kappa_md * c * f**2 for c in scen.c)


def test_toy_method_runs_through_the_cli(toy, tmp_path, capsys):
    path = tmp_path / "s.json"
    assert main(["scenario", "--preset", "small", "--seed", "2", "--out", str(path)]) == 0
    capsys.readouterr()
    assert main(["solve", str(path), "--method", "toy", "--seed", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    scen = sc.load(path)
    assert out["method"] == "toy" and out["status"] == "feasible" and out["seed"] == 5
    assert out["decision"]["site"] == ["MD"] * scen.n_tasks
    assert out["objective"] == pytest.approx(all_local_cost(scen, 1.0e9), rel=1e-12)


def test_toy_method_runs_through_a_sweep(toy):
    spec = sweep.scenario_spec("small", 3)
    run = sweep.make_run("solve", "toy", spec, root=7, settings={"frequency": 1.5e9})
    assert run.settings == {"frequency": 1.5e9}
    assert run.key != sweep.make_run("solve", "toy", spec, root=7).key  # settings are part of the key
    outcome = sweep.execute(run)
    assert outcome.error is None, outcome.error
    assert outcome.outputs["status"] == "feasible"
    assert outcome.outputs["objective"] == pytest.approx(all_local_cost(spec.build(), 1.5e9), rel=1e-12)


def test_unknown_settings_of_a_registered_method_are_rejected(toy):
    with pytest.raises(Exception, match="frobnicate"):
        sweep.make_run("solve", "toy", sweep.scenario_spec("small", 3), root=7, settings={"frobnicate": 1})


def test_the_toy_is_not_registered_outside_its_tests():
    assert "toy" not in registry.names("assignment")


TOY_PLANNER = registry.MethodSpec(name="toy", kind="planner", module="tests.toy_planner", settings="ToyPlannerSettings",
                                  summary="shortest octile path (test)")


@pytest.fixture
def toy_planner():
    yield from registered(TOY_PLANNER)


def test_toy_planner_runs_through_the_cli_and_a_sweep(toy_planner, tmp_path, capsys):
    path = tmp_path / "s.json"
    assert main(["scenario", "--preset", "small", "--seed", "4", "--out", str(path)]) == 0
    capsys.readouterr()
    results = {}
    for planner in ("toy", "exact"):
        assert main(["plan", str(path), "--planner", planner, "--json"]) == 0
        results[planner] = json.loads(capsys.readouterr().out)
    assert results["toy"]["status"] == "feasible"
    assert results["toy"]["R"] >= results["exact"]["R"] - 1e-9  # exact minimises R over grid paths
    outcome = sweep.execute(sweep.make_run("plan", "toy", sweep.scenario_spec("small", 4), root=1))
    assert outcome.error is None, outcome.error
    assert outcome.outputs["R"] == pytest.approx(results["toy"]["R"], rel=1e-12)


def test_bad_specs_and_settings_are_input_errors():
    """A bad spec, a taken name or bad settings values are bad input (exit 2 in the CLI), not
    an internal error."""
    from formulations.core.errors import InputError
    from formulations.mission import global_stop, tdo
    from formulations.core.termination import Termination
    from heuristics.assignment import ga

    bad = [lambda: registry.MethodSpec(name="x", kind="solver", module="m"),
           lambda: registry.MethodSpec(name="x", kind="assignment", module="m", capabilities={"fast"}),
           lambda: registry.register(registry.MethodSpec(name="ran", kind="assignment", module="elsewhere")),
           lambda: registry.names("solver"),
           lambda: ga.GaSettings(n_elites=-1),
           lambda: Termination(patience=0),
           lambda: tdo.TdoSettings(jobs=0),
           lambda: tdo.TdoSettings(search="everywhere"),
           lambda: global_stop.GlobalSettings(bounds=())]
    for make in bad:
        with pytest.raises(InputError):
            make()

