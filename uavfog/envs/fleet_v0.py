"""``uavfog.envs.fleet_v0``: the fleet mission of ``uavfog.envs.fleet`` as a PettingZoo
``ParallelEnv``, one agent per UAV (docs/envs.md "uavfog.envs.fleet_v0")::

    from uavfog.envs import fleet_v0
    env = fleet_v0.parallel_env(n_uav=3, preset="small")
    observations, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample(mask=infos[a]["action_mask"]) for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

Agents ``uav_0 .. uav_{U-1}``, each ``Discrete(9)`` (``Stop-v0``'s moves and "stop"), every
one alive until the episode ends, when they all terminate together with the same reward
(cooperative). ``env(...)`` is the same game as a PettingZoo AEC environment. Needs
``pettingzoo`` (the ``rl`` extra).
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from formulations.core.errors import InputError
from uavfog.envs.fleet import FleetMission, MissionView, agent_names
from uavfog.envs.rules import check_render_mode, checked_action
from uavfog.envs.stop import STOP
from uavfog.envs.world import RESET_KEYS

try:
    from pettingzoo import ParallelEnv
    from pettingzoo.utils.conversions import parallel_to_aec
except ImportError as error:  # pragma: no cover - the extra is installed in the tests
    raise ImportError("uavfog.envs.fleet_v0 needs pettingzoo: pip install 'uavfog[rl]'") from error


class FleetParallelEnv(MissionView, ParallelEnv):
    """The fleet mission, one agent per UAV (module doc). Keywords: ``FleetMission``'s
    (``n_uav``, scenario options, ``assign``, ``certificate``, ``reward``, ``slot_cap``,
    ``patch_radius``, ``work_map``, ``solver_seed``) and ``render_mode`` (None only);
    ``state()`` is ``Fleet-v0``'s observation."""

    metadata = {"name": "uavfog_fleet_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, *, render_mode: str | None = None, **options):
        check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.mission = FleetMission(**options)
        self.possible_agents = agent_names(self.mission.n_uav)
        self.agents: list[str] = []
        self._action_space = spaces.Discrete(STOP + 1)
        space = self.mission.observation_space
        self.state_space = spaces.Box(low=np.tile(space.low, self.mission.n_uav), high=np.tile(space.high, self.mission.n_uav),
                                      dtype=np.float32)
        self._np_random = None

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Box:
        return self.mission.observation_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_space

    def reset(self, seed=None, options=None):
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        self.mission.start(self._np_random, known_options(options))
        self.agents = list(self.possible_agents)
        return self._observations(), {a: self.mission.uav_info(u) for u, a in enumerate(self.agents)}

    def step(self, actions):
        if not self.agents:
            raise InputError("step: the episode has ended; call reset()")
        reward, done, end = self.mission.step(self.checked_actions(actions))
        agents = self.agents
        observations = self._observations()
        infos = {a: {**self.mission.uav_info(u), **end} for u, a in enumerate(agents)}
        rewards = dict.fromkeys(agents, float(reward))
        terminations = dict.fromkeys(agents, done)
        truncations = dict.fromkeys(agents, False)
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def checked_actions(self, actions) -> np.ndarray:
        """The agents' actions as an array (U,): a dict naming only agents of the episode,
        every flying UAV's action an element of its space (``rules.checked_action``); a
        stopped UAV may be left out. Anything else is an ``InputError``."""
        if not isinstance(actions, dict):
            raise InputError(f"actions: must be a dict from agent name to action, got {type(actions).__name__}")
        unknown = sorted(set(actions) - set(self.agents), key=str)
        if unknown:
            raise InputError(f"actions: unknown agent {unknown[0]!r} (expected one of {', '.join(self.agents)})")
        out = np.full(len(self.agents), STOP, dtype=np.int64)
        for u, agent in enumerate(self.agents):
            if agent in actions:
                out[u] = checked_action(self._action_space, actions[agent])
            elif not self.mission.stopped[u]:
                raise InputError(f"actions: no action for {agent}, which has not stopped")
        return out

    def action_mask(self, agent: str) -> np.ndarray:
        """(9,) int8: ``agent``'s allowed actions (a stopped UAV: only "stop")."""
        return self.mission.action_mask()[self.possible_agents.index(agent)]

    def action_masks(self, agent: str) -> np.ndarray:
        """(9,) bool: ``action_mask(agent)``, as sb3-contrib reads a mask."""
        return self.action_mask(agent).astype(bool)

    def render(self):
        return None

    def close(self):
        pass

    def _observations(self) -> dict:
        return {a: self.mission.observation(u) for u, a in enumerate(self.possible_agents) if a in self.agents}


def known_options(options: dict | None) -> dict | None:
    """``reset``'s options without the keys no uavfog environment knows, each dropped with a
    warning (PettingZoo's API test resets with ``options={"options": 1}``)."""
    if not options:
        return options
    unknown = sorted(set(options) - set(RESET_KEYS), key=str)
    for key in unknown:
        warnings.warn(f"reset options: unknown key {key!r} ignored (known: {', '.join(RESET_KEYS)})", stacklevel=3)
    return {k: v for k, v in options.items() if k in RESET_KEYS}


def parallel_env(**options) -> FleetParallelEnv:
    """The parallel environment (``FleetParallelEnv``'s keywords)."""
    return FleetParallelEnv(**options)


def env(**options):
    """The same game as a PettingZoo AEC environment (``parallel_to_aec``)."""
    return parallel_to_aec(parallel_env(**options))
