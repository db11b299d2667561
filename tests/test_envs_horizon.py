"""``uavfog/Horizon-v0`` (docs/envs.md): the API checker, one epoch per step with the
return -J, the certified hindsight optimum in the final info equal to ``uavfog stream``'s,
actions outside the space refused and bound-only methods refused (the rules every
environment follows are also tested for every registered id in tests/test_env_rules.py)."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uavfog.envs  # noqa: F401  (registers the ids)
from formulations import registry
from formulations.core import scenario as sc
from formulations.core.errors import InputError
from formulations.stream.model import HOVER, N_ACTIONS
from tests.support import run_cli_json
from uavfog.envs.horizon import HorizonEnv

SMALL = {"G": 8, "N_o_min": 6, "N_o_max": 6}


def test_check_env_passes_without_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gymnasium.make("uavfog/Horizon-v0", epochs=3, overrides=SMALL, assign="ca", certificate=False,
                                 render_mode="rgb_array").unwrapped)
    assert [str(w.message) for w in caught] == []


def _episode(env, rng, seed):
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        action = int(rng.choice(np.flatnonzero(env.unwrapped.action_masks())))
        obs, reward, terminated, truncated, info = env.step(action)
        total, steps = total + reward, steps + 1
        assert env.observation_space.contains(obs) and not truncated
        if terminated:
            return total, steps, info


def test_an_episode_is_one_epoch_per_step_its_return_is_minus_J_and_J_star_is_below():
    env = gymnasium.make("uavfog/Horizon-v0", epochs=4, overrides=SMALL, flight_model="rotary")
    rng = np.random.default_rng(0)
    total, steps, info = _episode(env, rng, 1)
    assert steps == 4 and total == -info["J"]
    assert info["lower_bound"] <= info["J_star"] <= info["J"] and info["regret"] >= 0
    assert info["certified_regret"] >= info["regret"] and info["certificate_status"] == "optimal"


def test_J_star_is_what_uavfog_stream_prints_for_the_same_scenario(tmp_path):
    env = HorizonEnv(epochs=3, overrides=SMALL, solver_seed=4)
    env.reset(seed=7)
    while env.epoch < env.epochs:
        *_, info = env.step(HOVER)
    path = tmp_path / "s.json"
    sc.save(env.stream.scenario, path)
    code, printed, err = run_cli_json("stream", path, "--epochs", "3", "--seed", "4")
    assert code == 0, err
    assert info["J_star"] == printed["J"] and info["lower_bound"] == printed["lower_bound"]
    code, stay, err = run_cli_json("stream", path, "--epochs", "3", "--policy", "stay", "--seed", "4")
    assert code == 0 and info["J"] == stay["J"], err


def test_actions_outside_the_space_raise_and_a_masked_move_hovers():
    env = HorizonEnv(epochs=3, overrides=SMALL, assign="ca", certificate=False)
    seed = next(s for s in range(100) if not env.reset(seed=s)[1]["action_mask"].all())
    env.reset(seed=seed)
    for bad in (-1, N_ACTIONS, 2.5, True, "1", np.array([0])):
        with pytest.raises(InputError, match="not in the action space"):
            env.step(bad)
    masked = int(np.flatnonzero(~env.action_masks())[0])
    *_, info = env.step(masked)
    assert info["refused"] and env.cell == (-1, -1) and info["flight"] == env.stream.hover_flight
    while env.epoch < env.epochs:
        *_, info = env.step(HOVER)
    assert "J_star" not in info and "J" in info
    with pytest.raises(InputError, match="reset"):
        env.step(HOVER)


def test_bound_only_methods_cannot_serve_the_batches():
    bound_only = [n for n in registry.names("assignment") if "bound_only" in registry.get("assignment", n).capabilities]
    assert bound_only
    for name in bound_only:
        for make in (lambda: HorizonEnv(assign=name), lambda: gymnasium.make("uavfog/Horizon-v0", assign=name)):
            with pytest.raises(InputError, match=f"assign: '{name}' returns a bound, not a decision") as caught:
                make()
            assert "\n" not in str(caught.value)


def test_action_masks_is_the_flat_boolean_mask_of_the_info():
    env = HorizonEnv(epochs=2, overrides=SMALL, assign="ca", certificate=False)
    _, info = env.reset(seed=3)
    masks = gymnasium.make("uavfog/Horizon-v0", epochs=2, overrides=SMALL, assign="ca", certificate=False)
    masks.reset(seed=3)
    got = masks.get_wrapper_attr("action_masks")()
    assert got.dtype == bool and got.shape == (N_ACTIONS,) and got[HOVER]
    assert np.array_equal(got, info["action_mask"].astype(bool)) and np.array_equal(got, env.action_masks())
