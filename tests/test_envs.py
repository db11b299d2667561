"""The Gymnasium environments (uavfog.envs, docs/envs.md): the API checker, seeding, vector
envs, and their numbers against the model and the certified global stop point."""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from formulations.core import scenario as sc
from formulations.core.model import MD, UAV, decision_from_json, evaluate, links
from formulations.mission import global_stop
from formulations.paths.exact import octile_path
from uavfog.envs import baselines
from uavfog.envs.assign import AssignEnv
from uavfog.envs.stop import STOP, StopEnv
from uavfog.envs.world import MOVES
from tests.support import run_process

from tests.support import vector_and_single_L

ROOT = Path(__file__).resolve().parents[1]



def random_episode(env, seed, rng):
    return baselines.run_episode(env, lambda e: baselines.RandomPolicy(rng), seed=seed)


# -- API --------------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ["uavfog/Stop-v0", "uavfog/Assign-v0"])
def test_check_env_passes_without_warnings(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gymnasium.make(env_id, render_mode="rgb_array").unwrapped)
    assert [str(w.message) for w in caught] == []


def test_make_by_module_id_in_a_fresh_interpreter():
    """Gymnasium 1.x loads no plug-ins by entry point: the ``module:id`` form imports us."""
    code = ("import gymnasium; e = gymnasium.make('uavfog.envs:uavfog/Stop-v0', certificate=False); e.reset(seed=0);"
            "a = gymnasium.make('uavfog/Assign-v0', certificate=False); a.reset(seed=0); print(e.spec.id, a.spec.id)")
    assert run_process("-c", code, ok=True).stdout.split() == ["uavfog/Stop-v0", "uavfog/Assign-v0"]


WORKERS = """
import sys
import gymnasium
from tests.support import run_process

if __name__ == "__main__":
    import uavfog.envs  # not run by a spawned worker
    env_id = sys.argv[1]
    make = lambda: gymnasium.make(env_id, stop_cost="field", certificate=False)
    venv = gymnasium.vector.AsyncVectorEnv([make, make], context="spawn")
    try:
        venv.reset(seed=[0, 1])
        print("rewards", venv.step([8, 8])[1].tolist())
    finally:
        venv.close()
"""


@pytest.mark.slow
def test_worker_processes_make_the_module_id(tmp_path):
    """docs/envs.md "Vector environments": spawned workers find ``uavfog.envs:...`` (and
    not the plain id, which only the parent registered)."""
    script = tmp_path / "workers.py"
    script.write_text(WORKERS)
    rewards = run_process(script, "uavfog.envs:uavfog/Stop-v0", ok=True).stdout.split("rewards")[1]
    assert all(r < 0 for r in json.loads(rewards))
    plain = run_process(script, "uavfog/Stop-v0", cwd=tmp_path)
    assert plain.returncode != 0 and "NamespaceNotFound" in plain.stderr


def test_same_seed_same_episode():
    env = StopEnv()
    actions = [0, 1, 2, 2, 5, STOP]
    episodes = []
    for _ in range(2):
        obs, _ = env.reset(seed=11)
        trace = [obs]
        for a in actions:
            obs, r, term, trunc, info = env.step(a)
            trace += [obs, r]
            if term:
                break
        episodes.append((trace, info["L"], info["scenario_seed"]))
    (t1, L1, s1), (t2, L2, s2) = episodes
    assert s1 == s2 and L1 == L2 and all(np.array_equal(a, b) for a, b in zip(t1, t2))
    env.reset(seed=12)
    assert env.scenario.seed != s1


@pytest.mark.parametrize("vector", [gymnasium.vector.SyncVectorEnv, gymnasium.vector.AsyncVectorEnv])
def test_vector_envs_match_single_envs(vector):
    L_vec, L_single = vector_and_single_L(vector, lambda: StopEnv(certificate=False), [3, 4], [[0, 2], [STOP, 1], [0, STOP]])
    assert L_vec == L_single


def test_assign_under_async_vector_env_matches_single_envs():
    seeds = [0, 1]
    venv = gymnasium.vector.AsyncVectorEnv([lambda: AssignEnv(certificate=False) for _ in seeds])
    try:
        venv.reset(seed=seeds)
        action = np.ones((2, venv.single_action_space.shape[0]), dtype=np.int64)
        _, rewards, terminated, _, _ = venv.step(action)
    finally:
        venv.close()
    for k, seed in enumerate(seeds):
        single = AssignEnv(certificate=False)
        single.reset(seed=seed)
        assert terminated[k] and rewards[k] == single.step(action[k])[1]


# -- Stop-v0 against the model and the certificate ----------------------------------------


def check_certificate(info):
    assert info["lower_bound"] <= info["L_glob"] <= info["L"]
    assert info["gap"] == pytest.approx(info["L"] / info["L_glob"] - 1)


def test_random_policy_respects_the_certificate():
    env, rng = StopEnv(), np.random.default_rng(0)
    for seed in range(4):
        check_certificate(random_episode(env, seed, rng))


@pytest.mark.slow
def test_random_policy_respects_the_certificate_many_seeds():
    env, rng = StopEnv(), np.random.default_rng(1)
    for seed in range(100, 160):
        check_certificate(random_episode(env, seed, rng))


def test_L_glob_equals_the_global_mission_command(tmp_path):
    env = StopEnv()
    info = baselines.run_episode(env, baselines.target_policy, seed=2)
    path = tmp_path / "scen.json"
    run_process("-m", "compare", "scenario", "--preset", "small", "--seed", info["scenario_seed"], "--out", path, ok=True)
    cli = json.loads(run_process("-m", "compare", "mission", path, "--method", "global", "--seed", env.solver_seed, "--json", ok=True).stdout)
    assert info["L_glob"] == pytest.approx(cli["L"], rel=1e-12)
    assert info["lower_bound"] == pytest.approx(cli["lower_bound"], rel=1e-12)


def test_stop_cost_is_the_model_at_the_flown_slots():
    """L = S*(q) + eps T E_u with T from the global stop's flight field on a shortest path,
    and S the model's value of the decision best returns there (an independent solve)."""
    from formulations import registry

    env = StopEnv(certificate=False)
    env.reset(seed=7)
    scen = env.scenario
    field = global_stop.flight_field(scen)
    goal = tuple(int(v) for v in np.argwhere(field.candidates)[-1])
    policy = baselines.PathPolicy(octile_path(scen.grid, field.start_cell, goal))
    obs, info = env.reset(seed=7)
    while True:
        obs, reward, term, _, info = env.step(policy.act(obs, info))
        if term:
            break
    assert info["t_stop"] == field.slots[goal] and tuple(info["stop_cell"]) == goal
    q = scen.grid.centre(np.array(goal))
    res = registry.load("assignment", "best").solve(scen, at=q, rng=env.solver_seed)
    S = float(evaluate(scen, res.decision, link=links(scen, q)).objective)
    eps_TE = scen.params.eps * info["t_stop"] * 0.5 * scen.params.M * scen.params.L * scen.params.v_max**2
    assert info["S"] == pytest.approx(S, rel=1e-12) and reward == pytest.approx(-(S + eps_TE), rel=1e-12)


@pytest.mark.parametrize("stop_cost", ["solve", "field"])
def test_every_reward_mode_has_the_same_return(stop_cost):
    returns = {}
    for mode in ("sparse", "flight", "dense"):
        env = StopEnv(reward=mode, stop_cost=stop_cost, certificate=False)
        env.reset(seed=5)
        total, rewards = 0.0, []
        for a in (0, 0, 1, 2, 2, STOP):
            _, r, term, _, info = env.step(a)
            total += r
            rewards.append(r)
            if term:
                break
        returns[mode] = (total, info["L"], rewards)
    assert returns["sparse"][0] == -returns["sparse"][1] and returns["sparse"][2][:-1] == [0.0] * (len(returns["sparse"][2]) - 1)
    for mode in ("flight", "dense"):
        assert returns[mode][0] == pytest.approx(-returns[mode][1], rel=1e-12) and returns[mode][1] == returns["sparse"][1]
    assert returns["dense"][2][0] < 0 and returns["dense"][2][-1] == 0.0  # the first step pays the cost of its state


def test_action_mask_is_the_grid_rule_and_a_refused_move_serves_the_batch_there():
    env = StopEnv(certificate=False, refused_cost=0.25)
    rng = np.random.default_rng(3)
    refused = 0
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        grid = env.scenario.grid
        for _ in range(40):
            x, y = env._x, env._y
            for k, (dx, dy) in enumerate(MOVES.tolist()):
                ok = bool(grid.is_free((x + dx, y + dy)) and (not (dx and dy) or (grid.is_free((x + dx, y)) and grid.is_free((x, y + dy)))))
                assert info["action_mask"][k] == ok
            assert info["action_mask"][STOP] == 1
            assert np.array_equal(env.action_masks(), info["action_mask"].astype(bool))
            blocked = np.flatnonzero(info["action_mask"] == 0)
            if len(blocked) and rng.random() < 0.3:
                here, slots = env.position, env._slots
                obs, r, term, trunc, info = env.step(int(rng.choice(blocked)))
                assert info["refused"] and info["forced_stop"] and term and not trunc
                assert np.array_equal(info["stop"], here) and info["t_stop"] == slots and r == -info["L"] - 0.25
                refused += 1
                break
            obs, _, term, _, info = env.step(int(rng.choice(np.flatnonzero(info["action_mask"][:STOP]))))
            if term:
                break
    assert refused > 0


def test_slot_cap_forces_the_stop():
    env = StopEnv(certificate=False, slot_cap=250)
    obs, info = env.reset(seed=1)
    steps = 0
    while True:
        obs, _, term, trunc, info = env.step(int(np.flatnonzero(info["action_mask"][:STOP])[0]))
        steps += 1
        if term:
            break
    assert info["forced_stop"] and info["t_stop"] >= 250 and steps <= 3


def test_render_draws_an_rgb_image():
    env = StopEnv(render_mode="rgb_array")
    env.reset(seed=0)
    baselines.run_episode(env, baselines.target_policy, seed=0)
    img = env.render()
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8 and len(np.unique(img.reshape(-1, 3), axis=0)) > 5


def test_target_and_tdo_policies_end_where_they_say():
    env = StopEnv()
    info = baselines.run_episode(env, baselines.target_policy, seed=3)
    scen = env.scenario
    assert tuple(info["stop_cell"]) == tuple(scen.grid.cell_of(scen.mds[sc.target_md(scen)]).tolist())
    check_certificate(baselines.run_episode(env, baselines.tdo_policy, seed=3))


# -- Assign-v0 ----------------------------------------------------------------------------


def test_assign_reward_is_the_model_and_respects_the_bound():
    env, rng = AssignEnv(), np.random.default_rng(0)
    for seed in range(4):
        env.reset(seed=seed)
        scen = env.scenario
        _, r, term, _, info = env.step(rng.integers(3, size=env.max_tasks))
        d = decision_from_json(info["decision"], scen)
        ev = evaluate(scen, d, link=links(scen, env.q))
        assert term and bool(ev.feasible) == info["feasible"] and info["S_decision"] == float(ev.objective)
        assert -r == info["S"] >= info["lower_bound"] * (1 - 1e-9)


def test_an_infeasible_assignment_is_not_run_and_pays_the_all_local_cost():
    """Every MD out of ``R_comm`` at the start: offloading every task is a site the links
    forbid, so the decision is infeasible, is not executed, and the reward is the all-local
    batch's (docs/envs.md)."""
    env = AssignEnv(overrides={"R_comm": 150.0}, certificate=False)
    for seed in range(3):
        env.reset(seed=seed)
        assert not env.action_mask()[:env.scenario.n_tasks, UAV].any()
        _, r, _, _, info = env.step(np.full(env.max_tasks, UAV))
        assert not info["feasible"]
        env.reset(seed=seed)
        _, local, _, _, fallback = env.step(np.full(env.max_tasks, MD))
        assert fallback["feasible"] and local == r == -fallback["S"]


def test_assign_best_sites_reach_the_bound_gap():
    """best's own sites, completed by the NLP, come within best's certified gap."""
    from formulations import registry

    env = AssignEnv(completion="nlp")
    env.reset(seed=1)
    res = registry.load("assignment", "best").solve(env.scenario, at=env.q, rng=0)
    action = np.zeros(env.max_tasks, dtype=np.int64)
    action[:env.scenario.n_tasks] = res.decision.site
    _, r, _, _, info = env.step(action)
    assert info["feasible"] and info["lower_bound"] <= -r <= info["S_best"] * (1 + 1e-6)


@pytest.mark.slow
def test_example_quick_run(tmp_path):
    import csv

    run_process(ROOT / "examples" / "envs_baselines.py", "--out", tmp_path, "--quick", timeout=900, ok=True)
    rows = list(csv.DictReader(open(tmp_path / "envs_baselines.csv")))
    assert rows
    for row in rows:
        L, L_glob, lb = float(row["L"]), float(row["L_glob"]), float(row["lower_bound"])
        assert lb <= L_glob <= L and float(row["gap"]) == pytest.approx(L / L_glob - 1)
    assert (tmp_path / "envs_learning.png").stat().st_size > 0


def test_bad_options_are_input_errors_naming_the_key():
    from formulations.core.errors import InputError

    with pytest.raises(InputError, match="reward"):
        StopEnv(reward="shaped")
    with pytest.raises(InputError, match="completion"):
        AssignEnv(completion="exact")
    with pytest.raises(InputError, match="'presett'"):
        StopEnv(certificate=False).reset(seed=0, options={"presett": "paper"})
    with pytest.raises(InputError, match="params.link_model"):
        StopEnv(certificate=False).reset(seed=0, options={"link_model": "fog"})
    for key, value in (("refused_cost", -1.0), ("refused_cost", float("nan")), ("slot_cap", 0), ("patch_radius", -1),
                       ("work_map", 0), ("stop_cost", "cheap"), ("scenario_pool", 0), ("render_mode", "human")):
        with pytest.raises(InputError, match=key):
            StopEnv(certificate=False, **{key: value})
    with pytest.raises(InputError, match="max_tasks"):
        AssignEnv(max_tasks=0)
