"""The rules every uavfog environment follows (uavfog.envs.rules, docs/envs.md): actions
outside the space raise, masks where sb3-contrib reads them, bound-only methods refused,
and Stop-v0's episodes that always end at a return no policy can push above -L_glob
(or, on the fast path, above -L_opt of the closed-form field)."""

from __future__ import annotations

import warnings
from dataclasses import replace

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces
from hypothesis import given, settings, strategies as st

from formulations import registry
from formulations.core import cache
from formulations.core.errors import InputError
from formulations.core.grid import Grid
from formulations.core.model import decision_from_json, evaluate
from formulations.core.scenario import generate, preset_params
from formulations.mission import global_stop
from uavfog.envs import ENV_IDS, baselines, field
from uavfog.envs.stop import STOP, StopEnv, default_slot_cap

from tests.support import out_of_space, play_episode, scenario_of

#: Tiny worlds (3 x 3 cells, 2 obstacles): every stop a policy reaches is solved in seconds.
TINY = {"G": 3, "N_o_min": 2, "N_o_max": 2}
TINY_SEEDS = (0, 1, 2)


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_every_action_outside_the_space_raises_through_gymnasium_make(env_id):
    env = gymnasium.make(env_id, certificate=False)
    obs, _ = env.reset(seed=0)
    for action in out_of_space(env.action_space):
        with pytest.raises(InputError, match="not in the action space"):
            env.step(action)
    again, _ = env.reset(seed=0)
    assert np.array_equal(obs, again)
    env.step(env.action_space.sample())  # the environment still takes actions of its space


def test_every_form_of_an_action_in_the_space_is_taken():
    from uavfog.envs.rules import checked_action

    for action in (3, np.int64(3), np.int8(3), np.array(3), np.array(3, dtype=np.uint8)):
        assert checked_action(spaces.Discrete(9), action) == 3
    space = spaces.MultiDiscrete(np.full(4, 3))
    for action in ([0, 1, 2, 1], (0, 1, 2, 1), np.array([0, 1, 2, 1], dtype=np.int32)):
        got = checked_action(space, action)
        assert got.dtype == np.int64 and got.tolist() == [0, 1, 2, 1]


def test_stop_v0_negative_moves_never_leave_the_map():
    """The old failure: step(-1) six times then "stop" served the batch off the map."""
    env = StopEnv(certificate=False, stop_cost="field")
    env.reset(seed=0)
    for _ in range(6):
        with pytest.raises(InputError):
            env.step(-1)
    *_, info = env.step(STOP)
    assert np.array_equal(info["stop"], env.scenario.uav_start) and tuple(info["stop_cell"]) == (-1, -1)


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_action_masks_reach_through_gymnasium_make(env_id):
    env = gymnasium.make(env_id, certificate=False)
    _, info = env.reset(seed=1)
    masks = env.get_wrapper_attr("action_masks")()
    space = env.action_space
    size = int(space.n) if isinstance(space, spaces.Discrete) else int(np.sum(space.nvec))
    assert masks.dtype == bool and masks.shape == (size,)
    assert np.array_equal(masks, np.asarray(info["action_mask"], dtype=bool).reshape(-1)) and masks.any()


def test_bound_only_methods_cannot_serve_a_batch():
    bound_only = [n for n in registry.names("assignment") if "bound_only" in registry.get("assignment", n).capabilities]
    assert "relax" in bound_only
    for name in bound_only:
        for make in (lambda: StopEnv(assign=name), lambda: gymnasium.make("uavfog/Stop-v0", assign=name)):
            with pytest.raises(InputError, match=f"assign: '{name}' returns a bound") as caught:
                make()
            assert "\n" not in str(caught.value)


# -- every episode ends, and no policy returns more than -L_glob ------------------------------


@pytest.fixture(scope="module")
def tiny_env():
    """One environment for every test below: its per-scenario caches make revisits free."""
    return StopEnv(overrides=TINY)


def play(env, actions, *, scenario_seed) -> tuple[float, int, dict]:
    """``play_episode`` of ``actions`` (cycled) on the scenario of ``scenario_seed``."""
    return play_episode(env, lambda info, k: int(actions[k % len(actions)]), scenario=scenario_of(env, scenario_seed))


def check_bounded(total: float, info: dict) -> None:
    assert info["lower_bound"] <= info["L_glob"] and total <= -info["L_glob"]


@pytest.mark.parametrize("scenario_seed", TINY_SEEDS)
def test_looping_policies_end_and_pay_at_least_L_glob(tiny_env, scenario_seed):
    env = tiny_env
    env.reset(seed=0, options={"scenario": scenario_of(env, scenario_seed)})
    mask = env.action_mask()
    refused = [a for a in range(STOP) if not mask[a]]
    if refused:  # bumping into a wall: one step, served where the UAV is
        total, steps, info = play(env, refused[:1], scenario_seed=scenario_seed)
        assert steps == 1 and info["refused"] and info["t_stop"] == 0
        check_bounded(total, info)
    move = int(np.flatnonzero(mask[:STOP])[0])
    back = (move + 4) % STOP  # the opposite move: back and forth until the slot cap
    total, steps, info = play(env, [move, back], scenario_seed=scenario_seed)
    assert info["forced_stop"] and not info["refused"] and info["t_stop"] >= env._cap
    check_bounded(total, info)


def random_steps_never_beat_L_glob(env, scenario_seeds, n_steps: int) -> None:
    """Uniform actions over the whole space (refused moves included), episode after
    episode, until ``n_steps`` steps: every episode ends and pays at least ``L_glob``."""
    rng = np.random.default_rng(7)
    steps = episodes = 0
    while steps < n_steps:
        total, k, info = play(env, rng.integers(STOP + 1, size=64), scenario_seed=scenario_seeds[episodes % len(scenario_seeds)])
        check_bounded(total, info)
        steps, episodes = steps + k, episodes + 1
    assert episodes > 100


def test_random_actions_over_ten_thousand_steps_never_beat_L_glob(tiny_env):
    random_steps_never_beat_L_glob(tiny_env, TINY_SEEDS[:1], 10_000)


@pytest.mark.slow
def test_random_actions_over_ten_thousand_steps_never_beat_L_glob_on_small_worlds():
    random_steps_never_beat_L_glob(StopEnv(), (0, 1, 2, 3), 10_000)


@settings(max_examples=80, deadline=None)
@given(actions=st.lists(st.integers(0, STOP), min_size=1, max_size=40), scenario_seed=st.sampled_from(TINY_SEEDS),
       reward=st.sampled_from(["sparse", "flight", "dense"]))
def test_no_action_sequence_beats_L_glob(tiny_env, actions, scenario_seed, reward):
    tiny_env.reward_mode = reward
    try:
        total, _, info = play(tiny_env, actions, scenario_seed=scenario_seed)
    finally:
        tiny_env.reward_mode = "sparse"
    # shaped rewards add up to -L up to the rounding of their sum
    assert total <= -info["L_glob"] * (1 - 1e-12) if reward != "sparse" else total <= -info["L_glob"]


@pytest.mark.parametrize("scenario_seed", TINY_SEEDS)
def test_the_shortest_path_to_the_global_stop_returns_minus_L_glob(tiny_env, scenario_seed):
    env = tiny_env
    env.reset(seed=0, options={"scenario": scenario_of(env, scenario_seed)})
    glob = env.certificate_of_scenario()
    if glob.stop_cell is None:
        actions = [STOP]
    else:
        actions = baselines.path_to(env, glob.stop_cell).actions
    total, _, info = play(env, actions, scenario_seed=scenario_seed)
    assert total == -info["L_glob"] and not info["forced_stop"]


def comb_scenario():
    """A 12 x 12 comb: walls with alternating gaps make the farthest cell's shortest path
    far longer than 2 G cells."""
    env = StopEnv(certificate=False, overrides={"G": 12, "N_o_min": 0, "N_o_max": 0})
    env.reset(seed=0)
    base = env.scenario
    blocked = np.zeros((12, 12), dtype=bool)
    for x in range(1, 12, 2):
        blocked[x, :] = True
        blocked[x, 11 if (x // 2) % 2 == 0 else 0] = False
    grid = Grid(blocked, base.grid.cell)
    return replace(base, grid=grid, uav_start=grid.centre(np.array([0, 0])))


def test_the_default_slot_cap_lets_every_shortest_path_arrive():
    scen = comb_scenario()
    ff = global_stop.flight_field(scen)
    far = tuple(int(v) for v in np.unravel_index(np.argmax(np.where(ff.candidates, ff.slots, -1)), ff.slots.shape))
    straight = np.ceil(2 * scen.params.G * scen.grid.cell / (scen.params.v_max * scen.params.L))
    assert ff.slots[far] > straight and default_slot_cap(scen, ff) > ff.slots[far]
    env = StopEnv(stop_cost="field", certificate=False)
    env.reset(seed=0, options={"scenario": scen})
    policy = baselines.path_to(env, far)
    for a in policy.actions:
        *_, terminated, _, info = env.step(a)
        if terminated:
            break
    assert tuple(info["stop_cell"]) == far and not info["forced_stop"] and info["t_stop"] == ff.slots[far]


# -- the fast path: the closed-form field --------------------------------------------------


def test_field_values_are_the_model_cost_of_a_complete_feasible_decision():
    env, rng = StopEnv(stop_cost="field", certificate=False), np.random.default_rng(0)
    for seed in range(6):
        info = baselines.run_episode(env, lambda e: baselines.RandomPolicy(rng), seed=seed)
        scen = env.scenario
        d = decision_from_json(info["decision"], scen)
        ev = evaluate(scen, d, at=info["stop"])
        assert info["assign"] == field.METHOD and bool(ev.feasible) and d.site.shape == (scen.n_tasks,)
        assert float(ev.objective) == pytest.approx(info["S"], rel=1e-12)
        assert env.cost_field()["field"].fallbacks == 0


def test_a_decision_the_model_rejects_falls_back_to_all_local(monkeypatch):
    from formulations.core.feasibility import all_local

    env = StopEnv(stop_cost="field", certificate=False)
    env.reset(seed=0)
    scen = env.scenario
    positions = np.vstack([scen.uav_start, scen.grid.centre(np.array([[3, 4], [10, 10]]))])
    monkeypatch.setattr(field, "choose_sites", lambda scenario, pos, table, values: np.full((len(pos), scenario.n_tasks), 7))
    f = field.compute(scen, positions)
    assert f.fallbacks == len(positions) and np.all(f.site == 0)
    assert [float(evaluate(scen, all_local(scen), at=q).objective) for q in positions] == f.S.tolist()


def test_field_is_never_below_the_certified_bound_and_best_is_close():
    from formulations.assignment import best

    env = StopEnv(stop_cost="field", certificate=False)
    env.reset(seed=3)
    f = env.cost_field()["field"]
    for k in (0, len(f.positions) // 2, len(f.positions) - 1):
        res = best.solve(env.scenario, at=f.positions[k], rng=0)
        assert res.lower_bound <= f.S[k] and f.S[k] <= 1.5 * res.objective


@pytest.fixture(scope="module")
def field_env():
    return StopEnv(stop_cost="field", certificate=False)


@settings(max_examples=60, deadline=None)
@given(actions=st.lists(st.integers(0, STOP), min_size=1, max_size=60), scenario_seed=st.integers(0, 5))
def test_no_action_sequence_beats_the_field_optimum(field_env, actions, scenario_seed):
    total, _, info = play(field_env, actions, scenario_seed=scenario_seed)
    assert total <= -info["L_opt"] and info["opt_gap"] >= 0


def test_the_field_optimum_is_attained_and_above_the_certified_lower_bound():
    env = StopEnv(stop_cost="field")
    for seed in range(2):
        env.reset(seed=seed)
        opt = env.cost_field()
        actions = [STOP] if opt["opt_cell"] == (-1, -1) else baselines.path_to(env, opt["opt_cell"]).actions
        total, _, info = play(env, actions, scenario_seed=env.scenario.seed)
        assert total == -info["L_opt"] and info["lower_bound"] <= info["L_opt"]


def test_a_corrupted_field_file_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    env = StopEnv(stop_cost="field", certificate=False)
    env.reset(seed=2)
    scen, positions = env.scenario, env.cost_field()["field"].positions
    fresh = field.compute(scen, positions)
    (entry,) = (tmp_path / field.FOLDER).glob("*.npz")
    with np.load(entry) as stored:
        arrays = dict(stored)
    tampered = dict(arrays, S=arrays["S"] * 0.5)  # the digest no longer matches
    for content in (tampered, None, dict(arrays, **{cache.DIGEST: np.array("0" * 64)})):
        if content is None:
            entry.write_bytes(entry.read_bytes()[:40])  # truncated
        else:
            with open(entry, "wb") as out:
                np.savez(out, **content)
        got = field.cached(scen, positions)
        assert np.array_equal(got.S, fresh.S) and np.array_equal(got.site, fresh.site)
        stored = cache.get(field.FOLDER, entry.stem, ("S", "site"))
        assert stored is not None and field.shaped(stored, len(positions), scen.n_tasks)


def test_a_scenario_pool_draws_from_its_first_seeds():
    env = StopEnv(stop_cost="field", certificate=False, scenario_pool=3)
    seeds = []
    for k in range(30):
        env.reset(seed=k)
        seeds.append(env.scenario.seed)
    params = preset_params("small")
    first = [s for s in range(50) if generate(params, s, preset="small").n_tasks > 0][:3]
    assert set(seeds) == set(first)
    assert [env.reset(seed=4) and env.scenario.seed for _ in range(2)] == [seeds[4]] * 2


# -- Assign-v0's flat observation ----------------------------------------------------------


def test_assign_observation_is_flat_rows_of_eight_features():
    from uavfog.envs.assign import FEATURES, AssignEnv

    env = AssignEnv(certificate=False)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (env.max_tasks * len(FEATURES),) and env.observation_space.contains(obs)
    rows = obs.reshape(env.max_tasks, len(FEATURES))
    n = env.scenario.n_tasks
    assert np.all(rows[:n, 0] == 1) and np.all(rows[n:] == 0)
    assert np.allclose(rows[:n, 1], env.scenario.s / (env.scenario.s + env.scenario.params.s_mean))


# -- stable-baselines3 and sb3-contrib, where installed -----------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_sb3_check_env_passes_without_warnings(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker", reason="stable-baselines3 is not installed "
                                      "(pip install 'uavfog[rl]')")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(gymnasium.make(env_id, certificate=False))
    assert [str(w.message) for w in caught] == []


@pytest.mark.slow
@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_maskable_ppo_trains_a_few_hundred_steps(env_id):
    pytest.importorskip("sb3_contrib", reason="sb3-contrib is not installed (pip install 'uavfog[rl]')")
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.utils import is_masking_supported

    kwargs = {"certificate": False, **({"stop_cost": "field"} if env_id == "uavfog/Stop-v0" else {})}
    env = gymnasium.make(env_id, **kwargs)
    assert is_masking_supported(env)
    model = MaskablePPO("MlpPolicy", env, n_steps=128, batch_size=64, seed=0, verbose=0)
    model.learn(total_timesteps=300)
    obs, _ = env.reset(seed=5)
    for _ in range(10_000):
        action, _ = model.predict(obs, action_masks=env.get_wrapper_attr("action_masks")(), deterministic=True)
        obs, _, terminated, truncated, info = env.step(action.item() if np.ndim(action) == 0 else action)
        if terminated or truncated:
            break
    assert terminated and not info.get("refused", False)
