"""``uavfog/Stop-v0``: where should the UAV serve the batch? (docs/envs.md, docs/model.md
sections 6, 7 and 9).

An episode is one mission on a seeded scenario. The UAV starts at ``q0`` and moves between
free cells (8 grid moves, no corner cutting); action ``STOP`` serves the whole batch from
where it is, and the episode's return is ``-L = -(S(q) + eps T E_u)``: ``S`` the batch
cost at ``q`` (``stop_cost="solve"``: the assignment method ``assign``, default ``best``,
certified, re-evaluated by the model, ``formulations.mission.search.certified_objective``;
``stop_cost="field"``: the closed-form decision of ``uavfog.envs.field``, the model's cost),
``T`` the slots flown (``formulations.mission.global_stop.slots_for_length`` of the flown
length ``|q0 - c0| + a * cells``, the first move leaving ``q0`` through its cell centre
``c0``, as the global stop point measures it), ``eps T E_u`` the flight term
(``formulations.core.flight``).

Every episode ends (docs/envs.md "Why every episode ends at a cost >= L_glob"): a move
the grid refuses serves the batch where the UAV is (``info["refused"]``), and a move that
brings ``T`` to the slot cap serves it there; the default cap exceeds the slots of every
shortest path to a reachable cell. So ``L >= L_glob >= lower_bound`` of the certified
global stop point (``formulations.mission.global_stop``), which ``info`` reports at the end,
and the policy that flies a shortest path to the global stop and stops returns ``-L_glob``.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from formulations.core import flight
from formulations.core.errors import InputError
from formulations.core.scenario import target_md
from formulations.mission import global_stop
from formulations.mission import run as mission
from formulations.mission.request import resolve_mission
from formulations.mission.search import certified_objective
from formulations.mission.tdo import slot_solver
from uavfog.envs import field
from uavfog.envs.rules import UavfogEnv, check_render_mode, checked_count, serving_method
from uavfog.envs.world import MOVE_CELLS, MOVES, Caches, ScenarioPool, episode_scenario, move_table

STOP = len(MOVES)
REWARDS = ("sparse", "flight", "dense")
STOP_COSTS = ("solve", "field")
#: The least default slot cap: the slots of 2 G cells of straight flight.
CAP_CELLS_PER_SIDE = 2.0
#: The method whose global stop point is the certificate (certified lower bound).
CERTIFIED = "best"


class StopEnv(UavfogEnv):
    """The stop-point environment (module doc; observation, action, reward and info in
    docs/envs.md). Keywords are the defaults of every episode; ``reset(options=...)``
    may change ``preset``, ``overrides``, ``link_model``, ``md_layout``, ``flight_model``
    and give ``scenario_seed`` (that scenario) or ``scenario`` (a ``Scenario`` object)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, *, preset: str = "small", overrides: dict | None = None, link_model: str | None = None,
                 md_layout: str | None = None, flight_model: str | None = None, assign: str = CERTIFIED,
                 stop_cost: str = "solve", certificate: bool = True, reward: str = "sparse", refused_cost: float = 0.0,
                 slot_cap: int | None = None, scenario_pool: int | None = None, patch_radius: int = 2,
                 work_map: int = 8, solver_seed: int = 0, render_mode: str | None = None):
        if reward not in REWARDS:
            raise InputError(f"reward: must be one of {REWARDS}, got {reward!r}")
        if stop_cost not in STOP_COSTS:
            raise InputError(f"stop_cost: must be one of {STOP_COSTS}, got {stop_cost!r}")
        check_render_mode(render_mode, self.metadata["render_modes"])
        if not (isinstance(refused_cost, (int, float)) and math.isfinite(refused_cost) and refused_cost >= 0):
            raise InputError(f"refused_cost: must be a finite number >= 0, got {refused_cost!r}")
        serving_method(assign)
        self._base = {"preset": preset, "overrides": overrides, "link_model": link_model, "md_layout": md_layout,
                      "flight_model": flight_model}
        self.assign, self.stop_cost, self.certificate, self.reward_mode = assign, stop_cost, certificate, reward
        self.refused_cost, self.solver_seed = float(refused_cost), solver_seed
        self.slot_cap = None if slot_cap is None else checked_count("slot_cap", slot_cap, 1)
        self.patch_radius = checked_count("patch_radius", patch_radius, 0)
        self.work_map = checked_count("work_map", work_map, 1)
        self.pool = None if scenario_pool is None else ScenarioPool(scenario_pool)
        self.render_mode = render_mode
        self.caches = Caches()
        self.observation_space = observation_space(self.patch_radius, self.work_map)
        self.action_space = spaces.Discrete(STOP + 1)
        self.scenario = None

    # -- episode --------------------------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        scenario = episode_scenario(self.np_random, self._base, options, pool=self.pool)
        self._start_episode(scenario)
        return self._observation(), self._step_info()

    def _start_episode(self, scenario) -> None:
        """The episode's state, on the scenario's tables (``tables``, cached per scenario)."""
        self.scenario = scenario
        self._cache = self.caches.get(scenario)
        t = self.tables()
        self._cell0, self._lead, self._cap = t["cell0"], t["lead"], t["cap"]
        self._step_m = scenario.params.v_max * scenario.params.L
        self._masks, self._patches, self._target, self._static = t["masks"], t["patches"], t["target"], t["static"]
        self._x, self._y = self._cell0
        self._cells = 0.0
        self._moved = False
        self._slots = 0
        self._paid = 0.0
        self._path = [scenario.uav_start.copy()]

    def tables(self) -> dict:
        """The per-scenario tables: start cell, lead ``|q0 - c0|``, the flight field of the
        global stop (``T(q)`` of every reachable cell), the slot cap, the move masks, the
        occupancy patches, the target and the static part of the observation."""
        tables = self._cache.tables
        if "stop" not in tables:
            scen = self.scenario
            grid = scen.grid
            flight_field = global_stop.flight_field(scen)
            cell0 = flight_field.start_cell
            allowed = move_table(grid.blocked)
            tables["stop"] = {
                "cell0": cell0, "flight": flight_field,
                "lead": float(np.hypot(*(scen.uav_start - grid.centre(np.array(cell0))))),
                "cap": self.slot_cap if self.slot_cap is not None else default_slot_cap(scen, flight_field),
                "masks": np.concatenate([allowed, np.ones(allowed.shape[:2] + (1,), dtype=bool)], axis=-1).astype(np.int8),
                "patches": occupancy_patches(grid.blocked, self.patch_radius),
                "target": scen.mds[target_md(scen)],
                "static": static_observation(scen, self.patch_radius, self.work_map),
            }
        return tables["stop"]

    def step(self, action):
        a = self.checked(action)
        if a == STOP:
            return self._finish(forced=False)
        if not self._masks[self._x, self._y, a]:
            return self._finish(forced=True, refused=True)
        dx, dy = MOVES[a]
        self._x += int(dx)
        self._y += int(dy)
        self._cells += MOVE_CELLS[a]
        self._moved = True
        self._path.append(self.position)
        self._slots = int(global_stop.slots_for_length(self.flown_length, self.scenario.params.v_max, self.scenario.params.L))
        if self._slots >= self._cap:
            return self._finish(forced=True)
        return self._observation(), self._pay(self.cost_so_far()), False, False, self._step_info()

    def action_mask(self) -> np.ndarray:
        """(9,) int8: the moves the grid allows from the UAV's cell, and "stop" (always 1)."""
        return self._masks[self._x, self._y].copy()

    @property
    def position(self) -> np.ndarray:
        """The UAV's position (m): ``q0`` before its first move, then its cell's centre."""
        if not self._moved:
            return self.scenario.uav_start.copy()
        return self.scenario.grid.centre(np.array([self._x, self._y]))

    @property
    def flown_length(self) -> float:
        """``|q0 - c0| + a * cells`` (m) once the UAV has moved, else 0 (module doc)."""
        return self._lead + self.scenario.grid.cell * self._cells if self._moved else 0.0

    @property
    def max_steps(self) -> int:
        """No episode of this scenario has more steps: every move adds at least one cell
        side ``a`` to the flown length, and the move that brings ``T`` to the cap ends it."""
        return int(math.ceil(self._cap * self._step_m / self.scenario.grid.cell)) + 1

    # -- the end of an episode --------------------------------------------------------------

    def _finish(self, *, forced: bool, refused: bool = False):
        """Serve the batch here: ``L = S(q) + eps T E_u`` and, with ``certificate``, the global stop."""
        scen = self.scenario
        q = self.position
        cell = (self._x, self._y) if self._moved else None
        S, status, decision = self.batch_cost(q, cell)
        flight_term = float(flight.flight_energy(scen.params, self._slots))
        L = float(flight.mission_cost(scen.params, S, self._slots))
        info = self._step_info(refused=refused)
        info.update(L=L, S=S, flight_energy=flight_term, t_stop=self._slots, stop=q, stop_cost=self.stop_cost,
                    assign=field.METHOD if self.stop_cost == "field" else self.assign, assign_status=status,
                    stop_cell=np.array(cell if cell is not None else (-1, -1), dtype=np.int64), forced_stop=forced,
                    scenario_seed=-1 if scen.seed is None else int(scen.seed))
        if decision is not None:
            info["decision"] = decision
        if self.stop_cost == "field":
            info.update(self.field_optimum_info(L))
        if self.certificate:
            info.update(certificate_info(self.certificate_of_scenario(), L))
        reward = self._pay(L) - (self.refused_cost if refused else 0.0)
        return self._observation(), reward, True, False, info

    def cost_so_far(self) -> float:
        """What the ``reward`` mode has charged by now (docs/envs.md "Reward"): nothing
        (``sparse``), the flight term ``eps T E_u`` (``flight``), or the whole cost
        ``S(q) + eps T E_u`` of stopping here (``dense``)."""
        if self.reward_mode == "sparse":
            return 0.0
        flight_term = float(flight.flight_energy(self.scenario.params, self._slots))
        if self.reward_mode == "flight":
            return flight_term
        S = self.batch_cost(self.position, (self._x, self._y) if self._moved else None)[0]
        return float(flight.mission_cost(self.scenario.params, S, self._slots))

    def _pay(self, cost: float) -> float:
        """The reward that brings the charge from what was paid to ``cost``: the rewards of an
        episode add up to minus its final ``L``."""
        reward, self._paid = self._paid - cost, cost
        return reward

    def batch_cost(self, q, cell) -> tuple[float, str, dict | None]:
        """``S(q)`` by ``stop_cost`` (module doc), its status and (field) the decision's JSON.
        ``solve``: the assignment method at q, re-evaluated by the model (cached per scenario and
        cell; the method runs with ``solver_seed``, as the certificate's)."""
        if self.stop_cost == "field":
            f = self.cost_field()
            k = 0 if cell is None else int(f["index"][cell])
            if k not in f["decisions"]:
                f["decisions"][k] = field.completed(self.scenario, f["field"].site[k], f["values"]).to_json()
            return float(f["field"].S[k]), "feasible", {key: list(v) for key, v in f["decisions"][k].items()}
        key = (self.assign, cell)
        if key not in self._cache.solves:
            solve_at = slot_solver(self.assign, self.scenario, seed=self.solver_seed)
            res = solve_at(q)
            self._cache.solves[key] = (float(certified_objective(self.scenario, res, q)), res.status)
        return (*self._cache.solves[key], None)

    def cost_field(self) -> dict:
        """The closed-form field over ``q0`` and every reachable cell (``uavfog.envs.field``,
        cached per scenario and on disk), the row of each cell (``index``), and the exact
        optimum of this environment's stop cost over every stop (``L_opt``, ``opt_cell``), and
        the decisions' JSON by row, made when first served."""
        tables = self._cache.tables
        if "field" not in tables:
            scen, ff = self.scenario, self.tables()["flight"]
            cells = np.argwhere(ff.candidates)
            f = field.cached(scen, np.vstack([scen.uav_start, scen.grid.centre(cells)]))
            index = np.full(ff.candidates.shape, -1, dtype=np.int64)
            index[tuple(cells.T)] = np.arange(1, len(cells) + 1)
            L = np.concatenate([[f.S[0]], f.S[1:] + flight.flight_energy(scen.params, ff.slots[tuple(cells.T)])])
            best = int(np.argmin(L))
            tables["field"] = {"field": f, "index": index, "L_opt": float(L[best]),
                               "opt_cell": (-1, -1) if best == 0 else tuple(int(v) for v in cells[best - 1]),
                               "values": field.fixed_values(scen), "decisions": {}}
        return tables["field"]

    def field_optimum_info(self, L: float) -> dict:
        """``L_opt`` (the exact optimum of the field's stop cost over every stop), its cell and
        the episode's gap to it."""
        f = self.cost_field()
        return {"L_opt": f["L_opt"], "opt_cell": np.array(f["opt_cell"], dtype=np.int64),
                "opt_gap": float(L / f["L_opt"] - 1.0) if f["L_opt"] > 0 else float(L - f["L_opt"])}

    def certificate_of_scenario(self) -> global_stop.GlobalResult:
        """The certified global stop point of the episode's scenario (computed once per scenario)."""
        if self._cache.certificate is None:
            request = resolve_mission(self.scenario, "global", assign=CERTIFIED, seed=self.solver_seed)
            self._cache.certificate = mission.run(request)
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
        return {"action_mask": self.action_mask(), "elapsed_slots": self._slots, "refused": refused}

    def render(self):
        if self.render_mode != "rgb_array" or self.scenario is None:
            return None
        from uavfog.envs.render import draw_mission

        glob = self._cache.certificate if self.certificate else None
        return draw_mission(self.scenario, np.array(self._path), glob)


def default_slot_cap(scenario, flight_field: global_stop.FlightField) -> int:
    """The larger of the slots of ``CAP_CELLS_PER_SIDE * G`` cells of straight flight and one
    more than the slots ``T(q)`` of the farthest reachable cell: every shortest path to a
    reachable cell ends below the cap (docs/envs.md)."""
    p, grid = scenario.params, scenario.grid
    straight = math.ceil(CAP_CELLS_PER_SIDE * p.G * grid.cell / (p.v_max * p.L))
    farthest = int(flight_field.slots[flight_field.candidates].max(initial=0))
    return int(max(straight, farthest + 1))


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


def gaps(L: float, L_glob: float, lower_bound: float) -> dict:
    """``L_glob``, ``lower_bound``, the episode's gap ``L / L_glob - 1`` and its certified gap
    ``L / lower_bound - 1`` (differences where the reference is not positive)."""
    return {
        "L_glob": float(L_glob), "lower_bound": float(lower_bound),
        "gap": float(L / L_glob - 1.0) if L_glob > 0 else float(L - L_glob),
        "certified_gap": float(L / lower_bound - 1.0) if lower_bound > 0 else float(L - lower_bound),
    }


def certificate_info(glob: global_stop.GlobalResult, L: float) -> dict:
    """The certificate keys of the final ``info`` (docs/envs.md): ``L_glob``, ``lower_bound``,
    the gap of this episode to ``L_glob`` and the certified gap to the lower bound."""
    return {
        **gaps(L, glob.L, glob.lower_bound),
        "glob_stop": np.asarray(glob.stop, dtype=float),
        "glob_stop_cell": np.array(glob.stop_cell if glob.stop_cell is not None else (-1, -1), dtype=np.int64),
        "glob_t_stop": int(glob.t_stop), "certificate_status": glob.status,
    }
