"""Properties every population heuristic (PSO, partial PSO, CA, GA) must have.

Feasibility and certified objectives on random scenarios, determinism, histories,
callbacks, a paired statistical test against RAN, and PSO against an independent
brute force on ``small`` batches.
"""

import itertools
import json

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.stats import wilcoxon

from compare.cli import main
from formulations.core.model import MD, Decision, evaluate, links
from formulations.core.feasibility import all_local
from formulations.core.scenario import save
from heuristics.assignment import ca, ga, pso, ran
from heuristics.assignment.encoding import random_channels
from formulations.core.termination import Termination
from compare.testing import make_scenario

METHODS = {
    "pso": (pso, pso.PsoSettings),
    "pso-partial": (pso, lambda **kw: pso.PsoSettings(partial=True, **kw)),
    "ca": (ca, ca.CaSettings),
    "ga": (ga, ga.GaSettings),
}


def quick(name, iterations=15):
    module, make = METHODS[name]
    return module, make(termination=Termination(max_iterations=iterations, patience=5))


def position(scen, seed):
    """The UAV start for even seeds, an MD's position (so something is in range) for odd ones."""
    return None if seed % 2 == 0 else scen.mds[seed % scen.K]


def check_result(scen, res, at):
    ev = evaluate(scen, res.decision, at)
    assert res.status == "feasible" and bool(ev.feasible), ev.violations()
    assert ev.violations() == []
    assert res.objective == float(ev.objective)
    assert len(res.history) == res.iterations >= 1
    assert np.all(np.diff(res.history) <= 0), "history must be non-increasing"
    assert res.history[-1] == pytest.approx(res.objective, rel=1e-12)
    assert res.n_evaluations >= res.iterations


def feasibility_run(name, preset, seeds, iterations):
    module, settings = quick(name, iterations)
    for seed in seeds:
        scen = make_scenario(preset, seed)
        at = position(scen, seed)
        check_result(scen, module.solve(scen, at=at, settings=settings, rng=seed), at)


@pytest.mark.parametrize("preset", ["paper", "small"])
@pytest.mark.parametrize("name", list(METHODS))
def test_feasible_and_certified_on_100_scenarios(name, preset):
    feasibility_run(name, preset, range(100), iterations=15)


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["paper", "small"])
@pytest.mark.parametrize("name", list(METHODS))
def test_feasible_and_certified_on_100_scenarios_full_budget(name, preset):
    feasibility_run(name, preset, range(100, 200), iterations=100)


def test_partial_variant_returns_fractions():
    scen = make_scenario("paper", 3)
    res = pso.solve(scen, at=scen.mds[0], settings=quick("pso-partial")[1], rng=1)
    x = res.decision.site
    assert res.decision.partial and x.shape == (scen.n_tasks, 3)
    assert np.allclose(x.sum(axis=-1), 1.0) and np.all(x >= 0)
    assert np.any((x > 0) & (x < 1)), "the partial variant should split some task"


@pytest.mark.parametrize("name", list(METHODS))
def test_same_seed_same_json_different_seed_different_history(name):
    module, settings = quick(name, 20)
    scen = make_scenario("paper", 5)
    a, b, c = (module.solve(scen, settings=settings, rng=s).to_json() for s in (7, 7, 8))
    for r in (a, b, c):
        r.pop("solve_time_s")
    assert json.dumps(a) == json.dumps(b)
    assert a["history"] != c["history"]


@pytest.mark.parametrize("name", list(METHODS))
def test_callback_sees_every_iteration(name):
    module, settings = quick(name, 12)
    scen = make_scenario("paper", 6)
    records = []
    res = module.solve(scen, settings=settings, rng=3, callback=records.append)
    assert [r.iteration for r in records] == list(range(1, res.iterations + 1))
    assert tuple(r.best_objective for r in records) == res.history
    assert records[-1].n_evaluations == res.n_evaluations
    assert np.all(np.diff([r.n_evaluations for r in records]) > 0)
    assert np.all(np.diff([r.elapsed_s for r in records]) >= 0)


@pytest.mark.parametrize("name", list(METHODS))
def test_generator_is_used_not_global_state(name):
    module, settings = quick(name, 5)
    scen = make_scenario("small", 2)
    np.random.seed(0)
    a = module.solve(scen, settings=settings, rng=np.random.default_rng(9)).history
    np.random.seed(1)
    b = module.solve(scen, settings=settings, rng=np.random.default_rng(9)).history
    assert a == b


@pytest.mark.parametrize("name", ["pso", "ca", "ga"])
def test_time_limit_stops_the_run(name):
    module, make = METHODS[name]
    scen = make_scenario("paper", 1)
    res = module.solve(scen, settings=make(termination=Termination(max_iterations=100, time_limit=1e-9, patience=1000)), rng=1)
    assert res.iterations == 0 and res.info["stop_reason"] == "time_limit" and res.status == "time_limit"
    # cut before its first population: the all-local decision, certified by the model
    assert np.array_equal(res.decision.site, all_local(scen).site)
    assert res.objective == float(evaluate(scen, all_local(scen)).objective)


@pytest.mark.parametrize("name", ["pso", "ca", "ga"])
def test_a_time_limit_ends_a_run_between_iterations(name):
    """With no other budget left to stop it, the run stops on its time limit after some
    iterations, each of them recorded and certified."""
    module, make = METHODS[name]
    scen = make_scenario("small", 2)
    module.solve(scen, settings=make(termination=Termination(max_iterations=1)), rng=2)  # kernels loaded
    settings = make(termination=Termination(max_iterations=10**6, time_limit=1.0, patience=10**6))
    res = module.solve(scen, settings=settings, rng=2)
    assert res.info["stop_reason"] == "time_limit" and res.status == "time_limit"
    assert 1 <= res.iterations == len(res.history) < settings.termination.max_iterations
    assert res.objective == float(evaluate(scen, res.decision).objective) == res.history[-1]


def test_the_time_limit_stops_a_run_whose_next_iteration_would_end_past_it():
    termination = Termination(time_limit=1.0, patience=3)
    history = [5.0, 4.0]
    assert termination.reason(history, elapsed_s=0.5, next_iteration_s=0.4) is None
    assert termination.reason(history, elapsed_s=0.5, next_iteration_s=0.5) == "time_limit"
    assert termination.reason(history, elapsed_s=1.2) == "time_limit"
    assert Termination(patience=3).reason(history, elapsed_s=1e9) is None


@pytest.mark.parametrize("name", ["pso", "ca", "ga"])
def test_a_limit_that_never_binds_changes_nothing(name):
    """The time limit's probe draws nothing: the same seed gives the same run."""
    module, make = METHODS[name]
    scen = make_scenario("small", 2)
    free = module.solve(scen, settings=make(termination=Termination(max_iterations=6, patience=5)), rng=3)
    limited = module.solve(scen, settings=make(termination=Termination(max_iterations=6, patience=5, time_limit=1e6)), rng=3)
    assert free.history == limited.history and np.array_equal(free.decision.channels, limited.decision.channels)
    assert np.array_equal(free.decision.site, limited.decision.site)


@pytest.mark.parametrize("name", ["pso", "ca", "ga"])
def test_beats_ran_on_30_paper_batches(name):
    """Paired one-sided Wilcoxon test on 30 seeded batches: the method's objective is below
    RAN's (p < 0.01) and its mean improvement is at least 10 % of RAN's mean objective."""
    module, make = METHODS[name]
    ours, base = [], []
    for seed in range(30):
        scen = make_scenario("paper", 1000 + seed)
        ours.append(module.solve(scen, settings=make(), rng=seed).objective)
        base.append(ran.solve(scen, rng=seed).objective)
    ours, base = np.array(ours), np.array(base)
    assert wilcoxon(base, ours, alternative="greater").pvalue < 0.01
    assert np.mean(base - ours) >= 0.10 * np.mean(base)


# ---------------------------------------------------------------------------------------
# Brute force on ``small``: every site vector, continuous variables by L-BFGS-B
# ---------------------------------------------------------------------------------------


def brute_force(scen, channels, link, n_starts=2, seed=0):
    """min over all 3^n site vectors (those the links allow) and over p_md, f_md, p_uav,
    f_uav in their bounds, with the given per-task channels on offloaded tasks.

    Independent of the heuristics' encoding and repair: the box-bounded continuous
    problem of every site vector is solved by scipy's L-BFGS-B (finite-difference
    gradients, one start at the box centre and random ones); all site vectors are solved
    together as one separable problem, so one model call scores them all. Budgets must
    not bind (checked by the caller), so every point of the box is feasible.
    """
    p = scen.params
    K, n = scen.K, scen.n_tasks
    lo = np.array([p.p_md_min] * K + [p.f_md_min] * K + [p.p_uav_min] * n + [p.f_uav_min] * n)
    hi = np.array([p.p_md_max] * K + [p.f_md_max] * K + [p.p_uav_max] * n + [p.f_uav_max] * n)
    D = len(lo)
    can = link.can_offload[scen.task_md]
    sites = np.array([s for s in itertools.product(range(3), repeat=n)
                      if not np.any((np.array(s) != MD) & ~can)], dtype=np.int64)
    V = len(sites)
    C = np.where(sites != MD, channels, 0.0)

    def objective(U, rows_site, rows_C):
        v = lo + U * (hi - lo)
        d = Decision(site=rows_site, channels=rows_C, p_md=v[:, :K], f_md=v[:, K:2 * K],
                     p_uav=v[:, 2 * K:2 * K + n], f_uav=v[:, 2 * K + n:])
        ev = evaluate(scen, d, link=link)
        assert ev.feasible.all()
        return ev.objective

    rep_site, rep_C = np.repeat(sites, D + 1, axis=0), np.repeat(C, D + 1, axis=0)
    steps = np.concatenate([np.zeros((1, D)), np.eye(D)])[None]

    def fun(flat):
        U = flat.reshape(V, D)
        h = np.where(U > 0.5, -1e-7, 1e-7)
        f = objective((U[:, None, :] + steps * h[:, None, :]).reshape(-1, D), rep_site, rep_C).reshape(V, D + 1)
        return f[:, 0].sum(), ((f[:, 1:] - f[:, :1]) / h).ravel()

    rng = np.random.default_rng(seed)
    best = np.inf
    for k in range(n_starts):
        start = np.full((V, D), 0.5) if k == 0 else rng.random((V, D))
        r = minimize(fun, start.ravel(), jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * (V * D),
                     options={"maxiter": 2000})
        best = min(best, float(objective(r.x.reshape(V, D), sites, C).min()))
    return best


def brute_force_gaps(seeds):
    gaps = []
    for seed in seeds:
        scen = make_scenario("small", seed)
        if not 1 <= scen.n_tasks <= 4:
            continue
        res = pso.solve(scen, rng=seed)
        channels = np.array(res.info["channels"])
        # The channel draw is the generator's first draw, so it is reproducible outside PSO.
        assert np.array_equal(channels, random_channels(scen, np.random.default_rng(seed)))
        p = scen.params
        assert channels.sum() <= p.N_c and scen.n_tasks * p.f_uav_max <= p.F_U, "budgets would bind"
        ref = brute_force(scen, channels, links(scen))
        assert res.objective >= ref * (1 - 1e-4), "PSO beat the brute force: the reference is unreliable"
        gaps.append(res.objective / ref - 1)
    return np.array(gaps)


def test_pso_reaches_brute_force_optimum_on_small():
    gaps = brute_force_gaps(range(30))
    assert len(gaps) >= 20
    assert np.mean(gaps <= 0.01) >= 0.9, gaps


@pytest.mark.slow
def test_pso_reaches_brute_force_optimum_on_small_many_seeds():
    gaps = brute_force_gaps(range(30, 130))
    assert len(gaps) >= 60
    assert np.mean(gaps <= 0.01) >= 0.9, gaps


@pytest.mark.parametrize("method", ["pso", "ga", "ca"])
def test_cli_solve(tmp_path, capsys, method):
    scen_file = tmp_path / "s.json"
    save(make_scenario("small", 4), scen_file)
    capsys.readouterr()
    assert main(["solve", str(scen_file), "--method", method, "--seed", "3", "--time-limit", "60", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == method and out["status"] == "feasible" and out["seed"] == 3
    assert len(out["history"]) == out["iterations"] and out["objective"] == pytest.approx(out["history"][-1])
