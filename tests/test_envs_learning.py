"""The tabular learners of ``uavfog.envs.learning`` (docs/envs.md "Baselines and a learner",
"Fleet baselines"): the Double Q update moves a value toward its target, greedy ties go to
"stop", the fleet learner is deterministic in its rng seed, and on a tiny fleet world
where flying pays it learns a placement better than staying and than random play."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from formulations.core.scenario import preset_params
from uavfog.envs import baselines, learning
from uavfog.envs.fleet import FleetEnv
from uavfog.envs.stop import STOP

from tests.support import ROOT, run_process, scenario_of

#: 4 x 4 cells on 400 m and a hundredth of the mass: flying pays, and every joint stop is
#: solved in a fraction of a second.
LIGHT = {"S": 400.0, "G": 4, "N_o_min": 2, "N_o_max": 2, "M": preset_params("small").M / 100}
#: Its scenario where the certified placement flies one UAV to a cell of its own.
FLIES = 6


@pytest.fixture(scope="module")
def worlds():
    """A certified evaluator and a training environment (no certificate) on ``LIGHT``."""
    return FleetEnv(n_uav=2, overrides=LIGHT), FleetEnv(n_uav=2, overrides=LIGHT, certificate=False)


def test_double_q_moves_toward_the_target_at_step_one_over_n():
    q = learning.DoubleQ(3, STOP + 1, init=-1.0)
    rng = np.random.default_rng(0)
    q.update(rng, 0, STOP, -0.25, None, None)  # first visit of (0, stop) in one table: the target itself
    assert q.Q[0, STOP] == pytest.approx((-0.25 + -1.0) / 2)
    k = int(np.flatnonzero(q.counts[:, 0, STOP])[0])
    q.tables[1 - k, 1] = -0.5
    q.tables[1 - k, 1, 2] = -0.1
    q.tables[k, 1, 2] = 5.0  # this table's greedy action at the next state, valued by the other table
    rng = np.random.default_rng(0)
    q.update(rng, 2, 0, -0.2, 1, np.array([0, 2, STOP]))
    j = int(np.flatnonzero(q.counts[:, 2, 0])[0])
    expected = -0.2 + (-0.1 if j == k else -0.5)  # the other table's value of this table's greedy action
    assert q.tables[j, 2, 0] == pytest.approx(expected)


def test_greedy_ties_go_to_stop_then_the_higher_index():
    row = np.zeros(STOP + 1)
    assert learning.greedy_action(row, np.arange(STOP + 1)) == STOP
    assert learning.greedy_action(row, np.array([1, 4])) == 4
    row[2] = 1.0
    assert learning.greedy_action(row, np.array([1, 2, STOP])) == 2


def test_fleet_state_sees_the_nearest_other_uav_and_whether_all_others_stopped(worlds):
    env, _ = worlds
    obs, info = env.reset(seed=0, options={"scenario": scenario_of(env, FLIES)})
    U = env.mission.n_uav
    own = obs.reshape(U, -1)[0]
    s = learning.fleet_state(own, U)
    assert 0 <= s < learning.FLEET_STATES and s // 6 == learning.stop_state(own)
    stopped = own.copy()
    stopped[-1] = 1.0  # the other UAV has stopped
    assert learning.fleet_state(stopped, U) == s + 1 - 2 * (s % 2)


def test_the_fleet_learner_is_deterministic_in_its_seed(worlds):
    env, train = worlds
    options = {"scenario": scenario_of(env, FLIES)}
    a, b, c = (learning.train_fleet(train, episodes=40, train_seeds=[0], rng=seed, options=options) for seed in (3, 3, 4))
    assert np.array_equal(a.tables, b.tables) and np.array_equal(a.counts, b.counts)
    assert not np.array_equal(a.tables, c.tables)


def test_the_fleet_learner_beats_staying_and_random_play_where_flying_pays(worlds):
    """Trained on one scenario where the certified placement flies a UAV, the greedy policy
    stops better than every UAV staying (the untrained greedy policy) and than random play's
    mean, and reaches L_glob: a wrong update (e.g. its sign flipped) fails this."""
    env, train = worlds
    options = {"scenario": scenario_of(env, FLIES)}
    q = learning.train_fleet(train, episodes=200, train_seeds=[0], rng=0, options=options)
    U = env.mission.n_uav
    def play(policy) -> dict:
        return baselines.run_episode(env, lambda env: policy, options=options)

    learned = play(learning.FleetQPolicy(q.Q, U))
    stay = play(learning.FleetQPolicy(np.zeros_like(q.Q), U))  # every tie goes to "stop"
    rng = np.random.default_rng(1)
    random_mean = np.mean([play(learning.FleetQPolicy(None, U, 1.0, rng))["L"] for _ in range(20)])
    assert stay["gap"] > 0.005 and learned["L"] < min(stay["L"], random_mean)
    assert learned["gap"] <= 1e-9 and learned["certificate_status"] == "optimal"


@pytest.mark.slow
def test_the_fleet_baselines_example_adds_the_learners_rows(tmp_path):
    run_process(ROOT / "examples" / "envs_fleet_baselines.py", "--out", tmp_path, "--held-out", "1", "--M-factor", "0.1",
                "--learner-episodes", "10", "--train-scenarios", "2", "--name", "x.csv", timeout=900, ok=True)
    rows = list(csv.DictReader(open(tmp_path / "x.csv")))
    assert [r["policy"] for r in rows] == ["random", "stay", "kmeans", "tdo", "global", "learner"]
    for row in rows:
        L, L_glob = float(row["L"]), float(row["L_glob"])
        assert float(row["lower_bound"]) <= L_glob <= L and float(row["gap"]) == pytest.approx(L / L_glob - 1)
