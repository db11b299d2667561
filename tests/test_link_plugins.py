"""Link models registered like methods (formulations/core/links.py): a link model from an
installed distribution's ``uavfog.link_models`` entry point works in ``solve`` and in a
sweep whose workers are fresh processes, and ``register_link_model`` guards its table."""

from __future__ import annotations

import json
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from formulations.core import links
from formulations.core.errors import InputError
from tests.support import installed_package, run_process

ROOT = Path(__file__).resolve().parents[1]

HALVED = '''
"""Half the free-space gain everywhere: keeps both properties of formulations.core.links."""
from formulations.core.links import LinkModel


class Halved(LinkModel):
    name = "halved"

    def apply(self, gain, in_range, los, params):
        return 0.5 * gain, in_range


def broken():
    raise RuntimeError("not a link model")
'''

ENTRY_POINTS = """\
[uavfog.link_models]
halved = byo_link_pkg.links:Halved
broken = byo_link_pkg.links:broken
"""


@pytest.fixture
def link_site(tmp_path):
    """A site directory with package ``byo_link_pkg`` and its ``.dist-info`` declaring it."""
    return installed_package(tmp_path / "site", "byo_link_pkg", {"links": textwrap.dedent(HALVED)}, "byo-link-pkg",
                             entry_points=ENTRY_POINTS)



SOLVE = """
import contextlib, io, json
import numpy as np
from compare.cli import main
from formulations.core import scenario as sc
from formulations.core.model import decision_from_json, evaluate, free_space_gain, links

assert main(["scenario", "--preset", "small", "--seed", "1", "--set", "link_model=halved", "--out", "s.json"]) == 0
out = io.StringIO()
with contextlib.redirect_stdout(out):
    code = main(["solve", "s.json", "--method", "exact", "--seed", "1", "--json"])
result = json.loads(out.getvalue())
scen = sc.load("s.json")
link = links(scen)
print(json.dumps({"code": code, "result": result, "link_model": scen.params.link_model,
                  "halved": bool(np.array_equal(link.gain, 0.5 * free_space_gain(scen.params, link.distance))),
                  "objective": float(evaluate(scen, decision_from_json(result["decision"], scen), link=link).objective)}))
"""


def test_entry_point_link_model_works_in_solve(link_site, tmp_path):
    """In a fresh interpreter that finds the plug-in only through its entry point:
    `scenario --set link_model=halved` is accepted and `solve --method exact` prices with
    it (its objective is the model's under the halved gains); the broken entry point next
    to it is a warning naming it, not a failure."""
    (tmp_path / "solve_it.py").write_text(SOLVE)
    proc = run_process("solve_it.py", paths=[link_site], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    checked = json.loads(proc.stdout.splitlines()[-1])
    assert checked["code"] == 0 and checked["link_model"] == "halved" and checked["halved"]
    assert checked["result"]["status"] == "optimal"
    assert checked["objective"] == pytest.approx(checked["result"]["objective"], rel=1e-12)
    assert "'broken'" in proc.stderr and "byo-link-pkg" in proc.stderr


SWEEP = '''
import json, sys
from compare import sweep
from compare.store import Store

spec = sweep.scenario_spec("small", 2, link_model="halved")
plain = sweep.scenario_spec("small", 2)
runs = [sweep.make_run("solve", "exact", s, root=3) for s in (spec, plain)]
runs.append(sweep.make_run("mission", "ca", spec, root=3, where={"planner": "straight", "stop": "search"}))
with Store(sys.argv[1]) as store:
    stats = sweep.run_sweep(runs, store, jobs=2, progress=False)
    rows = store.get([r.key for r in runs])
    print(json.dumps({"failed": stats.failed, "failures": store.failures(),
                      "outputs": [rows[r.key]["outputs"] for r in runs]}))
'''


@pytest.mark.slow
def test_entry_point_link_model_works_in_a_sweep_with_worker_processes(link_site, tmp_path):
    """Two joblib workers (fresh interpreters) find the plug-in through its entry point: no
    failed run, and the halved gains cost more than the free-space ones on the same batch."""
    (tmp_path / "sweep_it.py").write_text(SWEEP)
    proc = run_process("sweep_it.py", str(tmp_path / "runs.db"), paths=[link_site], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.splitlines()[-1])
    assert result["failed"] == 0, result["failures"]
    halved, plain, mission = result["outputs"]
    assert halved["status"] == plain["status"] == "optimal"
    assert halved["objective"] > plain["objective"]
    assert mission["L"] is not None and mission["L"] >= mission["S_at_stop"]


def test_register_link_model_refuses_what_is_not_one_and_a_taken_name():
    class Other(links.LinkModel):
        name = "distance"

        def apply(self, gain, in_range, los, params):
            return gain, in_range

    with pytest.raises(InputError, match="expected a LinkModel"):
        links.register_link_model(object())
    with pytest.raises(InputError, match="already registered"):
        links.register_link_model(Other)
    assert type(links.link_model("distance")) is links.Distance


def test_register_link_model_in_process_is_accepted_by_scenarios():
    from compare.testing import make_scenario
    from formulations.core.model import free_space_gain, links as links_at

    class Quarter(links.LinkModel):
        name = "quarter_test"

        def apply(self, gain, in_range, los, params):
            return 0.25 * gain, in_range

    links.register_link_model(Quarter)
    try:
        scen = make_scenario("small", 1, link_model="quarter_test")
        link = links_at(scen)
        assert np.array_equal(link.gain, 0.25 * free_space_gain(scen.params, link.distance))
    finally:
        links.unregister_link_model("quarter_test")
    with pytest.raises(InputError, match="quarter_test"):
        make_scenario("small", 1, link_model="quarter_test")
