"""``uavfog/Stop-v0``: where should the UAV serve the batch? (docs/envs.md, docs/model.md
sections 6, 7 and 9).

An episode is one mission on a seeded scenario. The UAV starts at ``q0`` and moves between
free cells (8 grid moves, no corner cutting); action ``STOP`` serves the whole batch from
where it is, with the assignment method ``assign`` (default ``best``, certified), and the
episode's return is ``-L = -(S(q) + eps T E_u)``: ``S`` the method's batch cost at ``q``
re-evaluated by the model (``formulations.mission.search.certified_objective``), ``T`` the
slots flown (``formulations.mission.global_stop.slots_for_length`` of the flown length
``|q0 - c0| + a * cells``, the first move leaving ``q0`` through its cell centre ``c0``, as
the global stop point measures it), ``eps T E_u`` the flight term
(``formulations.core.flight``). So ``L >= L_glob >= lower_bound`` of the certified global
stop point (``formulations.mission.global_stop``), which ``info`` reports at the end.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from formulations import registry
from formulations.core import flight
from formulations.core.errors import InputError
from formulations.core.scenario import target_md
from formulations.mission import global_stop
from formulations.mission.search import certified_objective
from formulations.mission.tdo import slot_solver
from uavfog.envs.world import MOVE_CELLS, MOVES, Caches, episode_scenario, move_table

STOP = len(MOVES)
REWARDS = ("sparse", "flight")
#: Default slot cap: the slots of 2 G cells of straight flight (a shortest path to any cell
#: is at most sqrt(2) G cells long).
CAP_CELLS_PER_SIDE = 2.0
#: The method whose global stop point is the certificate (certified lower bound).
CERTIFIED = "best"


class StopEnv(gym.Env):
    """The stop-point environment (module doc; observation, action, reward and info in
    docs/envs.md). Keywords are the defaults of every episode; ``reset(options=...)``
    may change ``preset``, ``overrides``, ``link_model``, ``md_layout``, ``flight_model``
    and give ``scenario_seed`` (that scenario) or ``scenario`` (a ``Scenario`` object)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, *, preset: str = "small", overrides: dict | None = None, link_model: str | None = None,
                 md_layout: str | None = None, flight_model: str | None = None, assign: str = CERTIFIED,
                 certificate: bool = True, reward: str = "sparse", refused_cost: float = 0.0,
                 slot_cap: int | None = None, patch_radius: int = 2, work_map: int = 8, solver_seed: int = 0,
                 render_mode: str | None = None):
        if reward not in REWARDS:
            raise InputError(f"reward: must be one of {REWARDS}, got {reward!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        registry.get("assignment", assign)
        self._base = {"preset": preset, "overrides": overrides, "link_model": link_model, "md_layout": md_layout,
                      "flight_model": flight_model}
        self.assign, self.certificate, self.reward_mode = assign, certificate, reward
        self.refused_cost, self.slot_cap, self.solver_seed = float(refused_cost), slot_cap, solver_seed
        self.patch_radius, self.work_map, self.render_mode = patch_radius, work_map, render_mode
        self.caches = Caches()
        self.observation_space = observation_space(patch_radius, work_map)
        self.action_space = spaces.Discrete(STOP + 1)
        self.scenario = None

    # -- episode --------------------------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        scenario = episode_scenario(self.np_random, self._base, options)
        self._start_episode(scenario)
        return self._observation(), self._step_info()

    def _start_episode(self, scenario) -> None:
        """Per-scenario tables (move masks, patches, the static part of the observation)."""
        self.scenario = scenario
        p, grid = scenario.params, scenario.grid
        self._cache = self.caches.get(scenario)
        self._cell0 = tuple(int(v) for v in grid.cell_of(scenario.uav_start))
        self._lead = float(np.hypot(*(scenario.uav_start - grid.centre(np.array(self._cell0)))))
        self._step_m = p.v_max * p.L
        cap = self.slot_cap if self.slot_cap is not None else math.ceil(CAP_CELLS_PER_SIDE * p.G * grid.cell / self._step_m)
        self._cap = int(cap)
        allowed = move_table(grid.blocked)
        self._masks = np.concatenate([allowed, np.ones(allowed.shape[:2] + (1,), dtype=bool)], axis=-1).astype(np.int8)
        self._patches = occupancy_patches(grid.blocked, self.patch_radius)
        self._target = scenario.mds[target_md(scenario)]
        self._static = static_observation(scenario, self.patch_radius, self.work_map)
        self._x, self._y = self._cell0
        self._cells = 0.0
        self._moved = False
        self._slots = 0
        self._n_refused = 0
        self._path = [scenario.uav_start.copy()]

    def step(self, action):
        a = int(action)
        if a == STOP:
            return self._finish(forced=False)
        if not self._masks[self._x, self._y, a]:
            self._n_refused += 1
            return self._observation(), -self.refused_cost, False, False, self._step_info(refused=True)
        dx, dy = MOVES[a]
        self._x += int(dx)
        self._y += int(dy)
        self._cells += MOVE_CELLS[a]
        self._moved = True
        self._path.append(self.position)
        slots = global_stop.slots_for_length(self.flown_length, self.scenario.params.v_max, self.scenario.params.L)
        reward = 0.0
        if self.reward_mode == "flight":
            reward = -(flight.flight_energy(self.scenario.params, int(slots)) - flight.flight_energy(self.scenario.params, self._slots))
        self._slots = int(slots)
        if self._slots >= self._cap:
            obs, stop_reward, terminated, truncated, info = self._finish(forced=True)
            return obs, reward + stop_reward, terminated, truncated, info
        return self._observation(), reward, False, False, self._step_info()

    @property
    def position(self) -> np.ndarray:
        """The UAV's position (m): ``q0`` before its first move, then its cell's centre."""
        if not self._moved:
            return self.scenario.uav_start.copy()
        return (np.array([self._x, self._y], dtype=float) + 0.5) * self.scenario.grid.cell

    @property
    def flown_length(self) -> float:
        """``|q0 - c0| + a * cells`` (m) once the UAV has moved, else 0 (module doc)."""
        return self._lead + self.scenario.grid.cell * self._cells if self._moved else 0.0

    # -- the end of an episode --------------------------------------------------------------

    def _finish(self, *, forced: bool):
        """Serve the batch here: ``L = S(q) + eps T E_u`` and, with ``certificate``, the global stop."""
        scen = self.scenario
        q = self.position
        cell = (self._x, self._y) if self._moved else None
        S, status = self.batch_cost(q, cell)
        flight_term = float(flight.flight_energy(scen.params, self._slots))
        L = float(flight.mission_cost(scen.params, S, self._slots))
        info = self._step_info()
        info.update(L=L, S=S, flight_energy=flight_term, t_stop=self._slots, stop=q, assign=self.assign,
                    assign_status=status, stop_cell=np.array(cell if cell is not None else (-1, -1), dtype=np.int64),
                    forced_stop=forced, n_refused=self._n_refused, scenario_seed=-1 if scen.seed is None else int(scen.seed))
        if self.certificate:
            info.update(certificate_info(self.certificate_of_scenario(), L))
        reward = -L if self.reward_mode == "sparse" else -S
        return self._observation(), reward, True, False, info

    def batch_cost(self, q, cell) -> tuple[float, str]:
        """``S_h(q)`` of the assignment method at q, re-evaluated by the model, and its status
        (cached per scenario and cell; the method runs with ``solver_seed``, as the certificate's)."""
        key = (self.assign, cell)
        if key not in self._cache.solves:
            solve_at = slot_solver(self.assign, self.scenario, seed=self.solver_seed)
            res = solve_at(q)
            self._cache.solves[key] = (float(certified_objective(self.scenario, res, q)), res.status)
        return self._cache.solves[key]

    def certificate_of_scenario(self) -> global_stop.GlobalResult:
        """The certified global stop point of the episode's scenario (computed once per scenario)."""
        if self._cache.certificate is None:
            self._cache.certificate = global_stop.solve(self.scenario, assign=CERTIFIED, rng=self.solver_seed)
        return self._cache.certificate

    # -- observation, info, render ------------------------------------------------------------

    def _observation(self) -> np.ndarray:
        obs = self._static.copy()
        S = self.scenario.params.S
        q = self.position
        obs[0], obs[1] = q / S
        obs[2] = min(self._slots / self._cap, 1.0)
        obs[4:6] = np.clip((self._target - q) / S, -1.0, 1.0)
        obs[6:6 + self._patches.shape[-1]] = self._patches[self._x, self._y]
        return obs

    def _step_info(self, refused: bool = False) -> dict:
        return {"action_mask": self._masks[self._x, self._y].copy(), "elapsed_slots": self._slots, "refused": refused}

    def render(self):
        if self.render_mode != "rgb_array" or self.scenario is None:
            return None
        from uavfog.envs.render import draw_mission

        glob = self._cache.certificate if self.certificate else None
        return draw_mission(self.scenario, np.array(self._path), glob)


def observation_space(patch_radius: int, work_map: int) -> spaces.Box:
    """The Box of docs/envs.md: position, elapsed slots, eps, vector to the target, the
    occupancy patch and the coarse work map."""
    n_patch, n_work = (2 * patch_radius + 1) ** 2, work_map**2
    low = np.zeros(6 + n_patch + n_work, dtype=np.float32)
    low[4:6] = -1.0
    return spaces.Box(low=low, high=np.ones_like(low), dtype=np.float32)


def occupancy_patches(blocked: np.ndarray, radius: int) -> np.ndarray:
    """``patches[x, y]``: the ``(2r+1)^2`` cells around (x, y), row-major in (dx, dy), 1 where
    blocked or off the map."""
    padded = np.pad(blocked.astype(np.float32), radius, constant_values=1.0)
    k = 2 * radius + 1
    windows = np.lib.stride_tricks.sliding_window_view(padded, (k, k))
    return np.ascontiguousarray(windows.reshape(blocked.shape[0], blocked.shape[1], k * k))


def work_fractions(scenario, size: int) -> np.ndarray:
    """The batch's work ``c`` summed over a ``size x size`` coarse grid of the area (by the
    cell of each task's MD), as fractions of the total (docs/envs.md)."""
    w = scenario.mds[scenario.task_md]
    idx = np.minimum((w / scenario.params.S * size).astype(np.int64), size - 1)
    out = np.zeros((size, size))
    np.add.at(out, (idx[:, 0], idx[:, 1]), scenario.c)
    total = out.sum()
    return out / total if total > 0 else out


def static_observation(scenario, patch_radius: int, size: int) -> np.ndarray:
    """The observation's fixed part (eps, the work map) with room for the moving part."""
    p = scenario.params
    n_patch = (2 * patch_radius + 1) ** 2
    obs = np.zeros(6 + n_patch + size * size, dtype=np.float32)
    obs[3] = min(p.eps / p.eps_max, 1.0) if p.eps_max > 0 else 0.0
    obs[6 + n_patch:] = work_fractions(scenario, size).ravel()
    return obs


def certificate_info(glob: global_stop.GlobalResult, L: float) -> dict:
    """The certificate keys of the final ``info`` (docs/envs.md): ``L_glob``, ``lower_bound``,
    the gap of this episode to ``L_glob`` and the certified gap to the lower bound."""
    return {
        "L_glob": float(glob.L), "lower_bound": float(glob.lower_bound),
        "gap": float(L / glob.L - 1.0) if glob.L > 0 else float(L - glob.L),
        "certified_gap": float(L / glob.lower_bound - 1.0) if glob.lower_bound > 0 else float(L - glob.lower_bound),
        "glob_stop": np.asarray(glob.stop, dtype=float),
        "glob_stop_cell": np.array(glob.stop_cell if glob.stop_cell is not None else (-1, -1), dtype=np.int64),
        "glob_t_stop": int(glob.t_stop), "certificate_status": glob.status,
    }
