"""Tabular Double Q-learning (numpy only) for the uavfog environments (docs/envs.md
"Baselines and a learner" and "Fleet baselines").

- ``DoubleQ``: two tables, each updated toward the other's value of its own greedy action
  (van Hasselt 2010), step size ``1/n`` per (state, action);
- ``greedy_action``: the best allowed action of a row, ties toward "stop" (then the higher
  action index), so an unseen state (every entry equal) stops;
- ``QPolicy`` and ``q_learning_episode``: one agent on ``uavfog/Stop-v0`` over the
  discretisation ``stop_state`` of its observation;
- ``FleetQPolicy``, ``fleet_q_learning_episode`` and ``train_fleet``: independent learners
  on ``uavfog/Fleet-v0``, one table per UAV (the rows ``u * FLEET_STATES + fleet_state`` of
  one ``DoubleQ``) over its own observation, every UAV a learner of the team's return. Not
  one shared table: UAVs with the same start see the same observation, and a shared greedy
  table would move them in lockstep where the optimum keeps one and flies the other;
- ``explore_rate``: epsilon decaying linearly from 1 to a floor.

Undiscounted: an episode's return is ``-L`` (the rewards of every reward mode add up to it).
"""

from __future__ import annotations

import numpy as np

from uavfog.envs.baselines import run_episode
from uavfog.envs.stop import STOP

#: ``stop_state``'s levels: elapsed slots, direction to the target MD (8 octants or "here"),
#: its distance, eps.
STOP_STATES = 5 * 9 * 4 * 3
#: ``fleet_state``'s extra levels: distance to the nearest other UAV, whether all others stopped.
NEAREST_LEVELS = (0.05, 0.2)
FLEET_STATES = STOP_STATES * (len(NEAREST_LEVELS) + 1) * 2


def stop_state(obs: np.ndarray) -> int:
    """A state index of a ``Stop-v0`` observation (or the first entries of a fleet agent's,
    which are ``Stop-v0``'s for that UAV): elapsed slots (5 levels), the direction (8
    octants, or "here") and distance (4 levels) to the target MD, and eps (3 levels)."""
    elapsed = 0 if obs[2] == 0 else 1 + min(int(obs[2] * 20), 3)
    v = obs[4:6]
    dist = float(np.hypot(*v))
    direction = 8 if dist < 0.05 else int(((np.arctan2(v[1], v[0]) + np.pi / 8) % (2 * np.pi)) // (np.pi / 4))
    level = int(np.searchsorted([0.05, 0.15, 0.3], dist, side="right"))
    eps = min(int(obs[3] * 3), 2)
    return ((elapsed * 9 + direction) * 4 + level) * 3 + eps


def fleet_state(obs: np.ndarray, n_uav: int) -> int:
    """A state index of one fleet agent's observation (``FleetMission.observation``: its
    ``Stop-v0`` entries, then every UAV's position / S and stopped flag): ``stop_state``
    of its own entries, the distance / S to the nearest other UAV (3 levels, below 0.05,
    0.2 or more) and whether every other UAV has stopped. The agent's own entry among the
    fleet positions is the one at its own position (any one of them when UAVs share it)."""
    own = np.asarray(obs[0:2], dtype=float)
    tail = np.asarray(obs[len(obs) - 3 * n_uav:], dtype=float)
    where, stopped = tail[:2 * n_uav].reshape(n_uav, 2), tail[2 * n_uav:]
    d = np.hypot(*(where - own).T)
    me = int(np.argmin(d))
    others = np.delete(d, me)
    nearest = int(np.searchsorted(NEAREST_LEVELS, others.min(), side="right")) if len(others) else len(NEAREST_LEVELS)
    all_stopped = int(np.delete(stopped, me).sum() == n_uav - 1)
    return (stop_state(obs) * (len(NEAREST_LEVELS) + 1) + nearest) * 2 + all_stopped


def greedy_action(row: np.ndarray, allowed: np.ndarray) -> int:
    """The allowed action of highest value in ``row``; among equal values "stop" first, then
    the higher action index (``allowed`` ascending, as ``np.flatnonzero`` of a mask gives)."""
    return int(allowed[::-1][int(np.argmax(row[allowed[::-1]]))])


def explore_rate(episode: int, episodes: int, *, floor: float = 0.05, over: float = 0.6) -> float:
    """Epsilon of training episode ``episode`` of ``episodes``: from 1 down to ``floor``,
    linearly over the first fraction ``over`` of them."""
    return max(floor, 1.0 - episode / (over * episodes))


class DoubleQ:
    """Double Q-learning (van Hasselt 2010): two tables, each updated toward the other's
    value of its own greedy action, so the max over noisy estimates does not inflate the
    value of moving on; step size 1/n per (state, action) (sample means: the returns of
    different scenarios share a state). ``Q`` (their mean) drives the policy."""

    def __init__(self, n_states: int, n_actions: int, init: float):
        self.tables = np.full((2, n_states, n_actions), float(init))
        self.counts = np.zeros((2, n_states, n_actions))

    @property
    def Q(self) -> np.ndarray:
        return self.tables.mean(axis=0)

    def update(self, rng, s, a, reward, next_s, next_allowed) -> None:
        """One transition ``(s, a, reward, next_s)``; ``next_s`` None at the end."""
        k = int(rng.integers(2))
        this, other = self.tables[k], self.tables[1 - k]
        target = reward
        if next_s is not None:
            target += other[next_s, next_allowed[int(np.argmax(this[next_s, next_allowed]))]]
        self.counts[k, s, a] += 1
        this[s, a] += (target - this[s, a]) / self.counts[k, s, a]


class QPolicy:
    """``Stop-v0``: greedy (or epsilon-greedy, from ``rng``) in the Q table over the allowed
    actions, ties as ``greedy_action``."""

    def __init__(self, Q, explore: float = 0.0, rng=None):
        self.Q, self.explore, self.rng = Q, explore, rng

    def act(self, obs, info) -> int:
        allowed = np.flatnonzero(info["action_mask"])
        if self.explore and self.rng.random() < self.explore:
            return int(self.rng.choice(allowed))
        return greedy_action(self.Q[stop_state(obs)], allowed)  # an unseen state serves the batch


def q_learning_episode(env, learner: DoubleQ, *, seed, explore, rng) -> float:
    """One ``Stop-v0`` training episode (undiscounted, sparse return ``-L``); returns L."""
    obs, info = env.reset(seed=seed)
    policy = QPolicy(learner.Q, explore, rng)
    while True:
        s, a = stop_state(obs), policy.act(obs, info)
        obs, reward, terminated, truncated, info = env.step(a)
        done = terminated or truncated
        learner.update(rng, s, a, reward, None if done else stop_state(obs), np.flatnonzero(info["action_mask"]))
        policy.Q = learner.Q
        if done:
            return info["L"]


class FleetQPolicy:
    """``Fleet-v0``: every flying UAV greedy (or epsilon-greedy, from ``rng``) in its own
    table (rows ``u * FLEET_STATES + fleet_state`` of ``Q``) over its allowed actions;
    ``act(obs, info)`` returns the actions (U,) (a stopped UAV's is "stop")."""

    def __init__(self, Q, n_uav: int, explore: float = 0.0, rng=None):
        self.Q, self.n_uav, self.explore, self.rng = Q, n_uav, explore, rng

    def states(self, obs) -> list[int]:
        return [u * FLEET_STATES + fleet_state(o, self.n_uav) for u, o in enumerate(np.asarray(obs).reshape(self.n_uav, -1))]

    def act(self, obs, info) -> np.ndarray:
        return self.act_in(self.states(obs), info)

    def act_in(self, states, info) -> np.ndarray:
        """``act`` at the UAVs' table rows ``states`` (``states(obs)``)."""
        actions = np.full(self.n_uav, STOP, dtype=np.int64)
        for u, (s, mask) in enumerate(zip(states, info["action_mask"])):
            if info["stopped"][u]:
                continue
            allowed = np.flatnonzero(mask)
            if self.explore and self.rng.random() < self.explore:
                actions[u] = int(self.rng.choice(allowed))
            else:
                actions[u] = greedy_action(self.Q[s], allowed)
        return actions


def fleet_q_learning_episode(env, learner: DoubleQ, *, seed, explore, rng, options: dict | None = None) -> float:
    """One ``Fleet-v0`` training episode of the independent learners after
    ``env.reset(seed, options)``; returns L. Each UAV's transitions run from its states
    while it flies to the step at which it stops, the end of its own episode: a flying
    step's reward is the team's reward of that step, the stopping step's the team's rewards
    from then to the end (with ``sparse``: 0 and ``-L``, the team's return). The updates are
    applied when the episode ends, UAV by UAV in time order (a stopped UAV's return depends
    on what the others do after it stopped)."""
    obs, info = env.reset(seed=seed, options=options)
    U = env.unwrapped.mission.n_uav
    policy = FleetQPolicy(learner.Q, U, explore, rng)
    rewards, steps = [], [[] for _ in range(U)]  # steps[u]: (step index, s, a, next_s, next_allowed)
    states = policy.states(obs)
    while True:
        flying = ~np.asarray(info["stopped"])
        actions = policy.act_in(states, info)
        obs, reward, terminated, truncated, info = env.step(actions)
        rewards.append(float(reward))
        after = policy.states(obs)
        for u in np.flatnonzero(flying):
            ends = bool(info["stopped"][u]) or terminated or truncated
            steps[u].append((len(rewards) - 1, states[u], int(actions[u]), None if ends else after[u],
                             np.flatnonzero(info["action_mask"][u])))
        if terminated or truncated:
            break
        states = after
    to_go = np.cumsum(rewards[::-1])[::-1]  # the team's rewards from each step to the end
    for u in range(U):
        for k, s, a, next_s, next_allowed in steps[u]:
            learner.update(rng, s, a, rewards[k] if next_s is not None else float(to_go[k]), next_s, next_allowed)
    return info["L"]


def train_fleet(env, *, episodes: int, train_seeds, rng=None, warm_up: int = 20, options: dict | None = None) -> DoubleQ:
    """The UAVs' Double Q tables after ``episodes`` training episodes on ``Fleet-v0``
    ``env`` (``certificate=False`` keeps them cheap), each reset to a seed drawn from
    ``train_seeds`` (with ``options``, e.g. ``{"scenario": scenario}`` to train on that one),
    epsilon ``explore_rate``, on the raw return ``-L``. The tables start at the mean return
    of ``warm_up`` uniformly random episodes on the first training seeds (neither optimistic
    nor pessimistic). ``rng``: None, a seed or a Generator; the same seed, the same tables."""
    rng = np.random.default_rng(rng)
    train_seeds = np.asarray(train_seeds, dtype=np.int64)
    U = env.unwrapped.mission.n_uav
    randomly = FleetQPolicy(None, U, 1.0, rng)
    warm = [run_episode(env, lambda env: randomly, seed=int(train_seeds[k % len(train_seeds)]), options=options)["L"]
            for k in range(warm_up)]
    learner = DoubleQ(U * FLEET_STATES, STOP + 1, -float(np.mean(warm)) if warm else 0.0)
    for episode in range(episodes):
        fleet_q_learning_episode(env, learner, seed=int(rng.choice(train_seeds)), explore=explore_rate(episode, episodes),
                                 rng=rng, options=options)
    return learner
