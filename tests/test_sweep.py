"""Sweep runner: stable keys, per-key seeds (SeedSequence.spawn), resume, joblib and Dask agree."""

from __future__ import annotations

import numpy as np
import pytest

from compare import sweep
from formulations import registry
from compare.store import Store
from formulations.core.scenario import dumps
from heuristics.assignment import pso, ran

SWARM = {"n_particles": 6, "termination": {"max_iterations": 4}}


def _runs(n=2):
    out = []
    for i in range(n):
        spec = sweep.scenario_spec("small", i)
        flown = sweep.scenario_spec("small", i, L=5.0)  # 50 m slots, as the reproduction flies
        out += [sweep.make_run("solve", "ran", spec, root=7),
                sweep.make_run("solve", "pso", spec, root=7, settings=SWARM),
                sweep.make_run("solve", "ca", spec, root=7, settings=SWARM, where={"at": [500.0, 500.0]}),
                sweep.make_run("plan", "exact", spec, root=7),
                sweep.make_run("mission", "ran", flown, root=7, where={"planner": "straight", "stop": "end"}),
                sweep.make_run("mission", "pso", flown, root=7, settings={"assign": SWARM},
                               where={"planner": "straight", "stop": "search"})]
    return out


def _rows(store):
    return {r["key"]: sweep.comparable(r["outputs"]) for r in store.rows()}


def test_keys_are_stable_and_distinguish_inputs():
    spec = sweep.scenario_spec("small", 3)
    a = sweep.make_run("solve", "pso", spec, root=1, settings=SWARM)
    assert a.key == sweep.make_run("solve", "pso", sweep.scenario_spec("small", 3), root=1, settings=SWARM).key
    # explicit defaults are the same settings: the key covers the full settings, not how they were given
    assert sweep.make_run("solve", "pso", spec, root=1).key == sweep.make_run("solve", "pso", spec, root=1, settings={"n_particles": 40}).key
    others = [sweep.make_run("solve", "pso", sweep.scenario_spec("small", 4), root=1, settings=SWARM),
              sweep.make_run("solve", "pso", spec, root=2, settings=SWARM),
              sweep.make_run("solve", "ga", spec, root=1),
              sweep.make_run("solve", "pso", spec, root=1, settings={**SWARM, "partial": True}),
              sweep.make_run("solve", "pso", spec, root=1, settings=SWARM, where={"at": [1.0, 2.0]}),
              sweep.make_run("solve", "pso", sweep.scenario_spec("small", 3, M=2.0), root=1, settings=SWARM)]
    assert len({a.key, *(o.key for o in others)}) == 7


def test_scenario_hash_is_the_file_bytes():
    import hashlib

    spec = sweep.scenario_spec("small", 5, eps_max=0.5)
    assert sweep.scenario_hash(spec) == hashlib.sha256(dumps(spec.build()).encode()).hexdigest()


def test_seed_comes_from_the_key_and_matches_spawn_semantics():
    keys = [r.key for r in _runs()]
    seeds = [sweep.run_seed(7, k) for k in keys]
    assert len(set(seeds)) == len(seeds)
    assert seeds == [sweep.run_seed(7, k) for k in reversed(keys)][::-1]
    assert sweep.run_seed(8, keys[0]) != seeds[0]
    # a SeedSequence with spawn key (i,) is spawn()'s i-th child: the construction run_seed relies on
    for i in range(3):
        assert np.array_equal(np.random.SeedSequence(7, spawn_key=(i,)).generate_state(4),
                              np.random.SeedSequence(7).spawn(3)[i].generate_state(4))


def test_execute_calls_the_method_with_the_run_seed():
    spec = sweep.scenario_spec("small", 1)
    for module, method, settings in ((ran, "ran", None), (pso, "pso", SWARM)):
        run = sweep.make_run("solve", method, spec, root=3, settings=settings)
        out = sweep.execute(run)
        assert out.error is None
        built = registry.build_settings(module.PsoSettings if method == "pso" else module.RanSettings, settings or {})
        direct = module.solve(spec.build(), settings=built, rng=sweep.run_seed(3, run.key))
        assert out.outputs["objective"] == direct.objective
        assert out.outputs["seed"] == sweep.run_seed(3, run.key)


def test_build_settings_nested():
    s = registry.build_settings(pso.PsoSettings, SWARM)
    assert s.n_particles == 6 and s.termination.max_iterations == 4 and s.termination.xi == 0.01
    with pytest.raises(ValueError):
        registry.build_settings(pso.PsoSettings, {"no_such": 1})


def test_resume_runs_only_what_is_missing(tmp_path):
    runs = _runs()
    with Store(tmp_path / "a.sqlite") as full:
        stats = sweep.run_sweep(runs, full, progress=False)
        assert (stats.total, stats.done, stats.failed) == (len(runs), len(runs), 0)
        reference = _rows(full)
    with Store(tmp_path / "b.sqlite") as part:
        sweep.run_sweep(runs[::3], part, progress=False)
        stats = sweep.run_sweep(runs + runs[:2], part, progress=False)  # duplicates are one run
        assert stats.resumed == len(runs[::3]) and stats.done == len(runs) - len(runs[::3])
        assert _rows(part) == reference


def test_failed_run_is_recorded_and_retried(tmp_path):
    bad = sweep.make_run("mission", "ran", sweep.scenario_spec("small", 0), root=1, where={"stop": "nowhere"})
    with Store(tmp_path / "f.sqlite") as st:
        stats = sweep.run_sweep([bad], st, progress=False)
        assert stats.failed == 1 and st.count() == 0 and "nowhere" in st.failures()[bad.key]
        assert sweep.run_sweep([bad], st, progress=False).failed == 1  # retried, not skipped


def test_unavailable_method_is_named(monkeypatch):
    ghost = registry.MethodSpec(name="ghost", kind="assignment", module="heuristics.ghost", settings="GhostSettings")
    registry.register(ghost)
    try:
        with pytest.raises(sweep.Unavailable, match="heuristics.ghost missing"):
            sweep.make_run("solve", "ghost", sweep.scenario_spec("small", 0), root=1)
    finally:
        registry.unregister("assignment", "ghost")


def test_joblib_and_dask_give_the_same_rows(tmp_path):
    runs = _runs(1)
    rows = {}
    for name, kw in (("serial", {"jobs": 1}), ("joblib", {"jobs": 2}), ("dask", {"backend": "dask", "jobs": 1})):
        with Store(tmp_path / f"{name}.sqlite") as st:
            assert sweep.run_sweep(runs, st, progress=False, **kw).failed == 0
            rows[name] = _rows(st)
    from dask.distributed import LocalCluster

    with (LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
          Store(tmp_path / "address.sqlite") as st):
        sweep.run_sweep(runs, st, progress=False, backend="dask", scheduler=cluster.scheduler_address)
        rows["address"] = _rows(st)
    assert len(rows["serial"]) == len(runs)
    assert rows["joblib"] == rows["serial"] == rows["dask"] == rows["address"]
