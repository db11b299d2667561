"""The fleet environments (uavfog.envs.fleet, docs/envs.md): ``uavfog.envs.fleet_v0`` under
PettingZoo's own API tests, ``uavfog/Fleet-v0`` the same game for one agent, same seed same
episode, the masks, actions outside the space refused, and no policy returning more than
-L_glob of the certified placement, which the placement's own cells attain and which
equals what ``uavfog mission --stop global`` prints."""

from __future__ import annotations

import json
import warnings
from dataclasses import replace

import numpy as np
import pettingzoo.test as pettingzoo_test
import pytest
import supersuit as ss
from hypothesis import given, settings, strategies as st

from compare.cli import main
from formulations.core import scenario as scenario_io
from formulations.core.errors import InputError
from formulations.core.scenario import preset_params
from formulations.mission import fleet_missions
from uavfog.envs import baselines, fleet_v0
from uavfog.envs.fleet import FleetEnv
from uavfog.envs.stop import STOP
from uavfog.envs.world import move_table

from tests.support import out_of_space, play_episode, scenario_of, vector_and_single_L

#: Coarse worlds (4 x 4 cells on 400 m, a tenth of the mass): flying pays, and every joint
#: stop a policy reaches is solved in a fraction of a second.
COARSE = {"S": 400.0, "G": 4, "N_o_min": 2, "N_o_max": 2, "M": preset_params("small").M / 10}
SEEDS = (0, 1, 2, 3)


@pytest.fixture(scope="module")
def fleet():
    """One environment (two UAVs) for the tests below: its per-scenario caches make revisits free."""
    return FleetEnv(n_uav=2, overrides=COARSE)


def play(env, act, *, scenario_seed=None, scenario=None) -> tuple[float, int, dict]:
    """``play_episode`` of ``act(info, k) -> actions (U,)`` on ``scenario`` or that of ``scenario_seed``."""
    return play_episode(env, act, scenario=scenario if scenario is not None else scenario_of(env, scenario_seed))


def check_bounded(total: float, info: dict) -> None:
    assert info["lower_bound"] <= info["L_glob"] <= info["L"] and total <= -info["L_glob"]
    assert info["certificate_status"] == "optimal"


# -- PettingZoo ---------------------------------------------------------------------------


def test_parallel_api_test_passes():
    env = fleet_v0.parallel_env(n_uav=2, overrides=COARSE)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pettingzoo_test.parallel_api_test(env, num_cycles=1000)
    # the one warning: the API test's reset(options={"options": 1}) names no uavfog option
    assert [str(w.message) for w in caught] == [
        "reset options: unknown key 'options' ignored (known: preset, overrides, link_model, md_layout, "
        "flight_model, scenario_seed, scenario)"]


def test_aec_api_test_passes():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the reset options warning above
        pettingzoo_test.api_test(fleet_v0.env(n_uav=3, overrides=COARSE), num_cycles=200)


def test_supersuit_vector_env_runs_the_fleet():
    par = fleet_v0.parallel_env(n_uav=2, overrides=COARSE, certificate=False)
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(par),
                                 num_vec_envs=2, num_cpus=0, base_class="gymnasium")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (4, fleet_v0.parallel_env(n_uav=2).observation_space("uav_0").shape[0])
    ended = 0
    for _ in range(3):
        obs, rewards, terms, truncs, infos = venv.step(np.full(4, STOP))
        ended += int(np.sum(terms))
        assert np.all(rewards < 0) and np.all(terms)
    assert ended == 12


def random_parallel_episode(env, seed, rng) -> tuple[list, list, dict]:
    observations, infos = env.reset(seed=seed)
    trace, rewards = [observations], []
    while env.agents:
        actions = {a: int(rng.choice(np.flatnonzero(infos[a]["action_mask"]))) for a in env.agents}
        observations, reward, _, _, infos = env.step(actions)
        trace.append(observations)
        rewards.append(reward)
    return trace, rewards, infos


def test_same_seed_same_episode():
    envs = [fleet_v0.parallel_env(n_uav=2, overrides=COARSE) for _ in range(2)]
    runs = [random_parallel_episode(env, 5, np.random.default_rng(3)) for env in envs]
    (trace_a, rewards_a, info_a), (trace_b, rewards_b, info_b) = runs
    assert len(trace_a) == len(trace_b) and rewards_a == rewards_b
    for a, b in zip(trace_a, trace_b):
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    assert info_a["uav_0"]["L"] == info_b["uav_1"]["L"] and info_a["uav_0"]["scenario_seed"] == info_b["uav_0"]["scenario_seed"]
    others = {envs[0].reset(seed=s)[1] and envs[0].scenario.seed for s in range(6, 10)}
    assert len(others | {info_a["uav_0"]["scenario_seed"]}) > 1


def test_the_parallel_and_the_gymnasium_forms_play_the_same_game():
    par, gym_env = fleet_v0.parallel_env(n_uav=3, overrides=COARSE), FleetEnv(n_uav=3, overrides=COARSE)
    observations, infos = par.reset(seed=11)
    obs, info = gym_env.reset(seed=11)
    rng = np.random.default_rng(0)
    while par.agents:
        assert np.array_equal(par.state(), obs) and np.array_equal(np.stack([infos[a]["action_mask"] for a in par.agents]),
                                                                   info["action_mask"])
        actions = np.array([rng.choice(np.flatnonzero(m)) for m in info["action_mask"]])
        observations, rewards, terms, _, infos = par.step({a: actions[u] for u, a in enumerate(par.agents)})
        obs, reward, terminated, _, info = gym_env.step(actions)
        assert set(rewards.values()) == {reward} and set(terms.values()) == {terminated}
    assert infos["uav_2"]["L"] == info["L"] and infos["uav_0"]["L_glob"] == info["L_glob"]


# -- actions and masks ----------------------------------------------------------------------


def test_actions_outside_the_space_or_the_episode_raise():
    env = fleet_v0.parallel_env(n_uav=2, overrides=COARSE, certificate=False)
    env.reset(seed=0)
    for action in out_of_space(env.action_space("uav_0")):
        with pytest.raises(InputError, match="not in the action space"):
            env.step({"uav_0": action, "uav_1": STOP})
    for actions, message in (([STOP, STOP], "must be a dict"), ({"uav_0": STOP, "uav_9": STOP}, "unknown agent 'uav_9'"),
                             ({"uav_0": STOP}, "no action for uav_1, which has not stopped")):
        with pytest.raises(InputError, match=message):
            env.step(actions)
    env.step({"uav_0": STOP, "uav_1": 0 if env.action_mask("uav_1")[0] else STOP})
    if env.agents:  # a stopped UAV may be left out
        env.step({"uav_1": STOP})
    assert not env.agents
    with pytest.raises(InputError, match="the episode has ended"):
        env.step({})


def test_masks_are_the_grid_rule_and_a_stopped_uav_stays():
    env = fleet_v0.parallel_env(n_uav=2, overrides=COARSE, certificate=False)
    _, infos = env.reset(seed=4)
    allowed = move_table(env.scenario.grid.blocked)
    rng = np.random.default_rng(1)
    stopped_at = None
    while env.agents:
        for u, agent in enumerate(env.agents):
            x, y = env.mission._cells[u]
            expect = np.append(allowed[x, y], True) if not env.mission.stopped[u] else np.eye(STOP + 1, dtype=bool)[STOP]
            assert infos[agent]["action_mask"].dtype == np.int8
            assert np.array_equal(infos[agent]["action_mask"].astype(bool), expect)
            assert np.array_equal(env.action_masks(agent), expect)
        if stopped_at is None:
            actions = {"uav_0": STOP, "uav_1": int(rng.choice(np.flatnonzero(infos["uav_1"]["action_mask"][:STOP])))}
        else:  # uav_0 has stopped: its moves change nothing
            actions = {"uav_0": int(rng.integers(STOP)), "uav_1": int(rng.choice(np.flatnonzero(infos["uav_1"]["action_mask"])))}
        _, _, _, _, infos = env.step(actions)
        if stopped_at is None:
            stopped_at = env.mission.positions[0].copy()
        assert np.array_equal(env.mission.positions[0], stopped_at) and env.mission._slots[0] == 0


def test_bound_only_methods_cannot_serve_a_fleet():
    for make in (lambda: FleetEnv(assign="relax"), lambda: fleet_v0.parallel_env(assign="relax")):
        with pytest.raises(InputError, match="assign: 'relax' returns a bound"):
            make()


@pytest.mark.parametrize(("options", "message"), [
    ({"n_uav": 0}, "n_uav: must be an integer >= 1"), ({"n_uav": 17}, r"n_uav: must be an integer in 1\.\.16"),
    ({"n_uav": 2.0}, "n_uav: must be an integer"), ({"reward": "dense"}, "reward: must be one of"),
    ({"preset": "huge"}, "preset: unknown preset"), ({"overrides": {"G": -1}}, "G"),
    ({"slot_cap": 0}, "slot_cap"), ({"render_mode": "human"}, "render_mode")])
def test_bad_options_are_input_errors(options, message):
    for make in (FleetEnv, fleet_v0.parallel_env):
        with pytest.raises(InputError, match=message):
            make(**options)


def test_a_scenario_of_another_fleet_size_is_refused():
    env = FleetEnv(n_uav=2)
    with pytest.raises(InputError, match="this environment flies a fleet of 2 UAVs, the scenario has a fleet of 3"):
        env.reset(seed=0, options={"overrides": {"n_uav": 3}})
    with pytest.raises(InputError, match="the scenario has one UAV"):
        env.reset(seed=0, options={"overrides": {"n_uav": 1}})


# -- no policy beats -L_glob, and the certified placement attains it --------------------------


@pytest.mark.parametrize("scenario_seed", SEEDS)
def test_looping_and_wall_bumping_policies_end_and_pay_at_least_L_glob(fleet, scenario_seed):
    scen = scenario_of(fleet, scenario_seed)
    fleet.reset(seed=0, options={"scenario": scen})
    masks = fleet.action_mask()
    move = [int(np.flatnonzero(m[:STOP])[0]) for m in masks]
    back = [(a + 4) % STOP for a in move]  # back and forth until each UAV's slot cap
    total, _, info = play(fleet, lambda info, k: np.array(move if k % 2 == 0 else back), scenario=scen)
    assert info["forced_stops"].all() and not info["refused_stops"].any() and np.all(info["t_stops"] >= fleet.mission.tables()["cap"])
    check_bounded(total, info)
    refused = [np.flatnonzero(~m[:STOP].astype(bool)) for m in masks]
    if all(len(r) for r in refused):  # every UAV into a wall: one step, served from the starts
        total, steps, info = play(fleet, lambda info, k: np.array([r[0] for r in refused]), scenario=scen)
        assert steps == 1 and info["refused_stops"].all() and not info["t_stops"].any()
        check_bounded(total, info)


def random_steps_never_beat_L_glob(env, scenario_seeds, n_steps: int, min_episodes: int) -> None:
    """Uniform joint actions over the whole space (refused moves included), episode after
    episode, until ``n_steps`` steps: every episode ends and pays at least ``L_glob``."""
    rng = np.random.default_rng(7)
    steps = episodes = 0
    while steps < n_steps:
        total, k, info = play(env, lambda info, k: rng.integers(STOP + 1, size=env.mission.n_uav),
                              scenario_seed=scenario_seeds[episodes % len(scenario_seeds)])
        check_bounded(total, info)
        steps, episodes = steps + k, episodes + 1
    assert episodes >= min_episodes


def test_random_actions_over_six_hundred_steps_never_beat_L_glob(fleet):
    random_steps_never_beat_L_glob(fleet, SEEDS[:2], 600, 30)


@pytest.mark.slow
def test_random_actions_over_ten_thousand_steps_never_beat_L_glob_with_three_uavs():
    random_steps_never_beat_L_glob(FleetEnv(n_uav=3, overrides=COARSE), SEEDS, 10_000, 500)


@settings(max_examples=60, deadline=None)
@given(actions=st.lists(st.tuples(st.integers(0, STOP), st.integers(0, STOP)), min_size=1, max_size=30),
       scenario_seed=st.sampled_from(SEEDS), reward=st.sampled_from(["sparse", "flight"]))
def test_no_joint_action_sequence_beats_L_glob(fleet, actions, scenario_seed, reward):
    fleet.mission.reward_mode = reward
    try:
        total, _, info = play(fleet, lambda info, k: np.array(actions[k % len(actions)]), scenario_seed=scenario_seed)
    finally:
        fleet.mission.reward_mode = "sparse"
    # shaped rewards add up to -L up to the rounding of their sum
    assert total <= -info["L_glob"] * (1 - 1e-12) if reward != "sparse" else total <= -info["L_glob"]


def stops_at_a_start_cell(env, stops) -> bool:
    """Whether a UAV of ``stops`` stops at the centre of its start cell (docs/envs.md: a grid
    path cannot end there after only ``|q0 - c0|`` of flight)."""
    starts = [tuple(f.start_cell) for f in env.mission.tables()["fields"]]
    return any(s["cell"] is not None and tuple(s["cell"]) == c0 for s, c0 in zip(stops, starts))


@pytest.mark.parametrize("scenario_seed", SEEDS)
def test_the_certified_placement_returns_minus_L_glob_unless_it_stops_at_a_start_cell(fleet, scenario_seed):
    scen = scenario_of(fleet, scenario_seed)
    fleet.reset(seed=0, options={"scenario": scen})
    at_start_cell = stops_at_a_start_cell(fleet, fleet.mission.certificate_of_scenario().stops)
    policy = baselines.fleet_policy(fleet, "global")
    total, _, info = play(fleet, lambda info, k: policy.act(info), scenario=scen)
    assert not info["forced_stops"].any()
    if at_start_cell:  # served from q0 instead: no better than L_glob, and here strictly worse
        assert total < -info["L_glob"]
    else:
        assert total == -info["L_glob"] and info["gap"] == 0.0
        assert np.array_equal(info["stop_cells"], info["glob_stop_cells"])


def test_the_coarse_worlds_have_both_kinds_of_certified_placement(fleet):
    kinds = set()
    for s in SEEDS:
        fleet.reset(seed=0, options={"scenario": scenario_of(fleet, s)})
        kinds.add(stops_at_a_start_cell(fleet, fleet.mission.certificate_of_scenario().stops))
    assert kinds == {True, False}


def test_some_certified_placement_flies_to_a_cell_of_its_own(fleet):
    """The coarse worlds exercise flying: a certified placement leaves a start for another cell."""
    flies = []
    for s in SEEDS:
        fleet.reset(seed=0, options={"scenario": scenario_of(fleet, s)})
        stops = fleet.mission.certificate_of_scenario().stops
        flies.append(any(st["cell"] is not None for st in stops) and not stops_at_a_start_cell(fleet, stops))
    assert any(flies)


@pytest.mark.parametrize("assign", ["ran", "best"])
def test_symmetric_uavs_exchanged_cost_the_same(assign):
    """Two UAVs from one start: "uav_0 moves, uav_1 stays" and the exchange are one placement
    (the batch is solved at the canonical order; with ``ran`` the two orders' own solves differ)."""
    env = FleetEnv(n_uav=2, overrides=COARSE, certificate=False, assign=assign)
    env.reset(seed=0, options={"scenario_seed": 0})
    base = env.scenario
    scen = replace(base, uav_starts=np.repeat(base.uav_starts[:1], 2, axis=0))
    env.reset(seed=0, options={"scenario": scen})
    move = int(np.flatnonzero(env.action_mask()[0][:STOP])[0])
    Ls = []
    for mover in (0, 1):
        actions = np.full(2, STOP)
        actions[mover] = move
        _, _, info = play(env, lambda info, k: actions if k == 0 else np.full(2, STOP), scenario=scen)
        Ls.append((info["L"], info["S"]))
    assert Ls[0] == Ls[1]


# -- the outcome is the mission's, and L_glob the command's ---------------------------------------


@pytest.mark.parametrize("kind", ["stay", "kmeans"])
def test_the_outcome_is_the_fleet_mission_of_the_same_stops(fleet, kind):
    compared = 0
    for scenario_seed in SEEDS:
        scen = scenario_of(fleet, scenario_seed)
        fleet.reset(seed=0, options={"scenario": scen})
        mission = fleet_missions.solve(scen, kind, seed=fleet.mission.solver_seed)
        if stops_at_a_start_cell(fleet, mission.stops):
            continue  # a start cell's centre: the grid policy serves from q0 instead (docs/envs.md)
        policy = baselines.fleet_policy(fleet, kind)
        _, _, info = play(fleet, lambda info, k: policy.act(info), scenario=scen)
        assert info["L"] == mission.L and info["S"] == mission.S
        assert np.array_equal(info["t_stops"], [s["slots"] for s in mission.stops])
        compared += 1
    assert compared >= 2


def test_L_glob_equals_the_mission_command(fleet, tmp_path, capsys):
    scen = scenario_of(fleet, 2)
    _, _, info = play(fleet, lambda info, k: np.full(2, STOP), scenario=scen)
    path = tmp_path / "fleet.json"
    scenario_io.save(scen, path)
    assert main(["mission", str(path), "--stop", "global", "--seed", str(fleet.mission.solver_seed), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert info["L_glob"] == cli["L"] and info["lower_bound"] == cli["lower_bound"]
    assert np.array_equal(info["glob_stops"], [s["position"] for s in cli["stops"]])



def test_fleet_v0_gymnasium_check_env_passes_without_warnings():
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gymnasium.make("uavfog.envs:uavfog/Fleet-v0", n_uav=2, overrides=COARSE).unwrapped)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("vector", ["SyncVectorEnv", "AsyncVectorEnv"])
def test_fleet_under_vector_envs_matches_single_envs(vector):
    import gymnasium

    actions = [[[0, STOP], [STOP, 2]], [[STOP, STOP], [1, 0]], [[STOP, STOP], [STOP, STOP]]]
    L_vec, L_single = vector_and_single_L(getattr(gymnasium.vector, vector),
                                          lambda: FleetEnv(n_uav=2, overrides=COARSE, certificate=False), [3, 4], actions)
    assert L_vec == L_single
