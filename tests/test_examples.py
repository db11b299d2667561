"""The examples (examples/, docs/plugins.md) run as a user runs them, in a subprocess with a
temporary output folder, and their outputs are checked against the model and independent
oracles (Moving AI's published optimal lengths, TDO's end-of-path candidate, the bounds)."""

from __future__ import annotations

import csv
import dataclasses
import json
import sqlite3
import tomllib
from pathlib import Path

import numpy as np
import pytest

from formulations import registry
from formulations.assignment import relax
from formulations.core import scenario as sc
from formulations.core.model import decision_from_json, evaluate, trajectory_value
from tests.support import run_process

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"



def test_greedy_gap_figure(tmp_path):
    out = tmp_path / "gap"
    run_process(EXAMPLES / "greedy" / "gap_figure.py", "--out", out, cwd=tmp_path, timeout=600, ok=True)
    assert (out / "fig_gap.png").stat().st_size > 0
    with open(out / "fig_gap.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {m: sum(r["method"] == m for r in rows) for m in ("greedy", "pso", "ca")} == {"greedy": 20, "pso": 20, "ca": 20}
    for r in rows:
        S, lb = float(r["objective"]), float(r["lower_bound"])
        assert S >= lb * (1 - 1e-7) and float(r["gap"]) == pytest.approx((S - lb) / lb)
    # every greedy objective is the model's value of the decision in the store
    with sqlite3.connect(out / "results.sqlite") as db:
        stored = [(json.loads(i), json.loads(o)) for i, o in db.execute("SELECT inputs, outputs FROM runs WHERE method = 'greedy'")]
    assert len(stored) == 20
    csv_objectives = sorted(float(r["objective"]) for r in rows if r["method"] == "greedy")
    model_objectives = []
    for inputs, outputs in stored:
        spec = inputs["scenario"]
        scen = sc.generate(sc.preset_params(spec["preset"], spec["overrides"]), spec["seed"], preset=spec["preset"])
        model_objectives.append(float(evaluate(scen, decision_from_json(outputs["decision"], scen)).objective))
    assert sorted(model_objectives) == pytest.approx(csv_objectives, rel=1e-12)
    # the bound is the relaxation's, recomputed here for one batch
    inputs = stored[0][0]["scenario"]
    scen = sc.generate(sc.preset_params(inputs["preset"], inputs["overrides"]), inputs["seed"], preset=inputs["preset"])
    lb = relax.solve(scen).lower_bound
    assert any(float(r["lower_bound"]) == pytest.approx(lb, rel=1e-9) for r in rows)


def test_users_pytest_file_passes(tmp_path):
    proc = run_process("-m", "pytest", "-q", "-p", "no:cacheprovider", EXAMPLES / "greedy" / "test_greedy.py", cwd=tmp_path, timeout=600, ok=True)
    assert " passed" in proc.stdout and "failed" not in proc.stdout and "error" not in proc.stdout.lower()


def test_greedy_plugin_pyproject_names_the_spec(monkeypatch):
    meta = tomllib.loads((EXAMPLES / "greedy" / "pyproject.toml").read_text())
    value = meta["project"]["entry-points"][registry.ENTRY_POINT_GROUP]["greedy"]
    module, attr = value.split(":")
    assert module in meta["tool"]["setuptools"]["py-modules"]
    monkeypatch.syspath_prepend(str(EXAMPLES / "greedy"))
    spec = getattr(__import__(module), attr)
    assert isinstance(spec, registry.MethodSpec) and spec.name == "greedy" and spec.module == module
    cls = spec.settings_class()
    assert dataclasses.is_dataclass(cls) and isinstance(spec.make_settings(), cls)


@pytest.mark.slow  # 36 s (OMPL and ACO on a 256 x 256 map): keeps the default run under 10 minutes
def test_movingai_paths(tmp_path):
    out = tmp_path / "movingai"
    run_process(EXAMPLES / "movingai_paths.py", "--out", out, cwd=tmp_path, timeout=600, ok=True)
    assert (out / "movingai_paths.png").stat().st_size > 0
    rows = json.loads((out / "movingai_paths.json").read_text())["rows"]
    assert len(rows) == 3
    for row in rows:
        # Moving AI's own optimal octile length is an independent oracle for the exact planner
        assert row["octile"]["length"] == pytest.approx(row["optimal_length"], abs=1e-6)
        exact, aco, ompl, lb = row["exact"], row["aco"], row["ompl"], row["euclid"]["lower_bound"]
        assert exact["R"] <= aco["R"] + 1e-9  # exact is R-optimal over grid paths
        flown = [r for r in (exact, aco, ompl, row["octile"]) if r["R"] is not None]
        for r in flown:
            assert lb <= r["length"] + 1e-9 and r["length"] <= r["R"] + 1e-9
            assert trajectory_value(np.asarray(r["path"]), phi=2.0).R == pytest.approx(r["R"], rel=1e-9)


def test_mission(tmp_path):
    out = tmp_path / "mission"
    proc = run_process(EXAMPLES / "mission_tdo.py", "--out", out, cwd=tmp_path, timeout=600, ok=True)
    assert (out / "mission.png").stat().st_size > 0
    res = json.loads((out / "mission.json").read_text())
    scen = sc.load(out / "scenario.json")
    for r in res.values():
        assert r["L"] == pytest.approx(r["S_at_stop"] + r["flight_energy"], rel=1e-12)
        decision = decision_from_json(r["decision"], scen)
        assert float(evaluate(scen, decision, at=r["stop"]).objective) == pytest.approx(r["S_at_stop"], rel=1e-9)
    assert res["ca"]["t_stop"] == res["ca"]["T_end"]
    assert res["tdo"]["L"] <= res["ca"]["L"] + 1e-9  # the path's end is one of TDO's candidates
    assert "global" in res, proc.stdout  # this uavfog has the global stop
    assert res["global"]["lower_bound"] <= res["global"]["L"] + 1e-9  # its certificate


@pytest.mark.slow  # 15 s: ten certified episodes with their hindsight optima
def test_horizon_baselines_rows_hold_the_certificate(tmp_path):
    """examples/horizon_baselines.py: every policy under both flight models, each episode's
    J at least the hindsight optimum, at least its proven lower bound, regrets as defined."""
    out = tmp_path / "horizon.csv"
    run_process(EXAMPLES / "horizon_baselines.py", "--epochs", "2", "--held-out", "1", "--out", out, cwd=tmp_path,
                timeout=600, ok=True)
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    assert sorted((r["flight_model"], r["policy"]) for r in rows) == sorted(
        (m, p) for m in ("paper", "rotary") for p in ("stay", "patrol", "busiest", "greedy", "receding"))
    for r in rows:
        J, J_star, lb = float(r["J"]), float(r["J_star"]), float(r["lower_bound"])
        assert lb <= J_star <= J and float(r["regret"]) == pytest.approx(J / J_star - 1, abs=1e-15)
        assert float(r["certified_regret"]) == pytest.approx(J / lb - 1, abs=1e-15)
