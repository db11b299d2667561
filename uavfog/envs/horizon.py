"""``uavfog/Horizon-v0``: where should the UAV be while the batches keep coming?
(docs/envs.md, docs/model.md section 11).

An episode is one stream of ``epochs`` batches on a seeded scenario. Each step is one
epoch: the agent sees the epoch's batch (its work map in the observation), hovers or makes
one of the 8 grid moves (no corner cutting), and the batch is served where the UAV arrives:
the reward is ``-(S_e + eps E_fly(e))``, ``S_e`` the assignment method's objective on the
epoch's batch there (re-evaluated by the model, ``formulations.stream.nodes``) and ``eps
E_fly`` the epoch's flight (``formulations.stream.model``). The episode ends after the last
epoch, so the return is ``-J``, the stream's cost (the same float), and ``info`` then
carries the certified hindsight optimum ``J_star`` (``formulations.stream.hindsight``,
what ``uavfog stream --policy hindsight --seed <solver_seed>`` prints) and its
``lower_bound``: ``lower_bound <= J_star <= J`` for every policy, the environment's own
method and seed pricing both.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from formulations.core.errors import InputError
from formulations.core.scenario import target_md
from formulations.stream import hindsight
from formulations.stream.model import HOVER, N_ACTIONS, START, Stream, check_epochs
from formulations.stream.nodes import Nodes
from formulations.stream.policies import EpochView, make_policy
from uavfog.envs.rules import UavfogEnv, check_render_mode, checked_count, serving_method
from uavfog.envs.stop import observation_space, occupancy_patches, static_observation
from uavfog.envs.world import Caches, episode_scenario

#: The method whose hindsight optimum is the certificate (certified lower bound).
CERTIFIED = "best"


class HorizonEnv(UavfogEnv):
    """The stream environment (module doc; observation, action, reward and info in
    docs/envs.md). Keywords are the defaults of every episode; ``reset(options=...)`` may
    change the scenario options of ``Stop-v0`` (``preset``, ``overrides``, ``link_model``,
    ``md_layout``, ``flight_model``, ``scenario_seed``, ``scenario``)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, *, preset: str = "small", epochs: int = 10, overrides: dict | None = None,
                 link_model: str | None = None, md_layout: str | None = None, flight_model: str | None = None,
                 assign: str = CERTIFIED, certificate: bool = True, patch_radius: int = 2, work_map: int = 8,
                 solver_seed: int = 0, render_mode: str | None = None):
        check_render_mode(render_mode, self.metadata["render_modes"])
        serving_method(assign)
        self.epochs = check_epochs(epochs)
        self._base = {"preset": preset, "overrides": overrides, "link_model": link_model, "md_layout": md_layout,
                      "flight_model": flight_model}
        self.assign, self.certificate, self.solver_seed = assign, certificate, solver_seed
        self.patch_radius = checked_count("patch_radius", patch_radius, 0)
        self.work_map = checked_count("work_map", work_map, 1)
        self.render_mode = render_mode
        self.caches = Caches()
        self.observation_space = observation_space(self.patch_radius, self.work_map)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.stream = None

    # -- episode --------------------------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        scenario = episode_scenario(self.np_random, self._base, options)
        self.stream = Stream(scenario, self.epochs)
        self._cache = self.caches.get(scenario)
        self.nodes = self._cache.solves.setdefault(("nodes", self.assign), Nodes(
            self.stream, self.assign, seed=self.solver_seed))
        self._patches = occupancy_patches(scenario.grid.blocked, self.patch_radius)
        self.epoch, self.cell = 0, START
        self._J, self._n_refused = 0.0, 0
        self._cells = []
        return self._observation(), self._step_info()

    def action_mask(self) -> np.ndarray:
        """The actions allowed now (bool, ``N_ACTIONS``): the moves the grid allows, then hover."""
        return self.stream.allowed(self.cell).copy()

    def step(self, action):
        if self.stream is None or self.epoch >= self.epochs:
            raise InputError("step: call reset first (the episode has ended)")
        a = self.checked(action)
        refused = not self.action_mask()[a]
        if refused:
            a, self._n_refused = HOVER, self._n_refused + 1
        flight = self.stream.flight(self.cell, a)
        self.cell = self.stream.next_cell(self.cell, a)
        value = self.nodes.value(self.epoch, self.cell)
        cost = value.objective + flight
        self._J = self._J + cost
        self._cells.append(self.cell)
        info = {"S": value.objective, "flight": flight, "cost": cost, "assign_status": value.status}
        self.epoch += 1
        done = self.epoch == self.epochs
        if done:
            info.update(self._final_info())
        return self._observation(), -cost, done, False, {**self._step_info(refused=refused), **info}

    # -- the end of an episode ------------------------------------------------------------

    def _final_info(self) -> dict:
        """``J``, the cells flown and, with ``certificate``, the hindsight optimum and regrets."""
        scen = self.stream.scenario
        info = {"J": self._J, "cells": np.array([list(c) for c in self._cells], dtype=np.int64),
                "n_refused": self._n_refused, "scenario_seed": -1 if scen.seed is None else int(scen.seed)}
        if self.certificate:
            best = self.certificate_of_scenario()
            info.update(J_star=best.J, lower_bound=best.lower_bound, regret=self._J / best.J - 1.0,
                        certified_regret=self._J / best.lower_bound - 1.0, certificate_status=best.status)
        return info

    def certificate_of_scenario(self):
        """The certified hindsight optimum of the episode's stream (once per scenario and
        horizon), priced by the environment's nodes when they are ``best``'s."""
        key = ("hindsight", self.epochs)
        if key not in self._cache.solves:
            nodes = self.nodes if self.assign == CERTIFIED else self._cache.solves.setdefault(
                ("nodes", CERTIFIED), Nodes(self.stream, CERTIFIED, seed=self.solver_seed))
            self._cache.solves[key] = hindsight.solve(self.stream, nodes)
        return self._cache.solves[key]

    # -- observation, info, render ----------------------------------------------------------

    def _observation(self) -> np.ndarray:
        """Stop-v0's layout (docs/envs.md) with entry 2 the epoch index ``e / H``, the target
        the current batch's busiest MD and the work map the current batch's."""
        batch = self.stream.batch(min(self.epoch, self.epochs - 1))
        obs = static_observation(batch, self.patch_radius, self.work_map)
        S = batch.params.S
        q = self.stream.position(self.cell)
        x, y = self.stream.start_cell if self.cell == START else self.cell
        obs[0], obs[1] = q / S
        obs[2] = self.epoch / self.epochs
        if batch.n_tasks:
            obs[4:6] = np.clip((batch.mds[target_md(batch)] - q) / S, -1.0, 1.0)
        obs[6:6 + self._patches.shape[-1]] = self._patches[x, y]
        return obs

    def _step_info(self, refused: bool = False) -> dict:
        return {"action_mask": self.action_mask().astype(np.int8), "epoch": self.epoch, "refused": refused}

    def render(self):
        if self.render_mode != "rgb_array" or self.stream is None:
            return None
        from uavfog.envs.render import draw_mission

        path = np.array([self.stream.position(START)] + [self.stream.position(c) for c in self._cells])
        return draw_mission(self.stream.batch(min(self.epoch, self.epochs - 1)), path)


class OnlinePolicy:
    """An online policy of ``formulations.stream.policies`` (``name``, ``settings``) acting in
    a ``HorizonEnv`` (or a wrapper of one): ``act(obs, info) -> action``, seeing what the
    policy sees there (the epoch's batch and the environment's node costs of that epoch)."""

    def __init__(self, env, name: str, settings=None):
        self.env, self.policy = env.unwrapped, make_policy(name, settings)

    def act(self, obs, info) -> int:
        env = self.env
        return self.policy.act(EpochView(env.stream, env.nodes, env.epoch), env.cell)
