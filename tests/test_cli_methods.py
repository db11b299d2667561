"""Every ``--method`` through the real CLI: one JSON object on stdout, nothing else there,
an objective that ``uavfog evaluate`` reproduces, and bounds below every objective."""

import json

import pytest

from formulations import registry
from tests.support import run_process

METHODS = registry.names("assignment")


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "s.json"
    run_process("-m", "compare", "scenario", "--preset", "paper", "--seed", "21", "--out", path, ok=True)
    return path


def solve(scenario_file, method, *extra):
    proc = run_process("-m", "compare", "solve", scenario_file, "--method", method, "--seed", "3", "--json", *extra)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == 1, f"{method} printed more than one line on stdout: {proc.stdout[:300]!r}"
    return json.loads(lines[0])


@pytest.fixture(scope="module")
def results(scenario_file):
    # the position of the first MD: its own tasks at least can be offloaded
    from formulations.core import scenario as sc

    x, y = sc.load(scenario_file).mds[0]
    return {m: solve(scenario_file, m, "--at", f"{x},{y}") for m in METHODS}, f"{x},{y}"


@pytest.mark.parametrize("method", sorted(METHODS))
def test_method_json_is_certified_by_evaluate(method, results, scenario_file, tmp_path):
    res, at = results
    r = res[method]
    assert r["method"] == method
    if r["decision"] is None:
        assert r["status"] == "bound" and r["lower_bound"] is not None
        return
    path = tmp_path / "r.json"
    path.write_text(json.dumps(r))
    proc = run_process("-m", "compare", "evaluate", scenario_file, path, "--at", at, "--json", timeout=120)
    ev = json.loads(proc.stdout)
    assert ev["feasible"], ev["violations"]
    assert ev["objective"] == pytest.approx(r["objective"], rel=1e-12)


def test_every_lower_bound_is_below_every_objective(results):
    res, _ = results
    bounds = [r["lower_bound"] for r in res.values() if r["lower_bound"] is not None]
    objectives = [r["objective"] for r in res.values() if r["objective"] is not None]
    assert bounds and objectives
    assert max(bounds) <= min(objectives) * (1 + 1e-12)
