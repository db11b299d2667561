"""Where should each UAV of a fleet serve the batch? The fleet mission of ``uavfog/Fleet-v0``
(this module, one centralised Gymnasium agent) and of ``uavfog.envs.fleet_v0`` (PettingZoo,
one agent per UAV): docs/envs.md, docs/model.md sections 12 and 13.

An episode is one mission of U UAVs on a seeded scenario with a fleet (``n_uav``). Every UAV
starts at its ``q0_u`` and moves between free cells as in ``Stop-v0`` (8 grid moves, no
corner cutting, the first move leaving ``q0_u`` through its cell centre; ``T_u`` the slots
of its flown length, ``global_stop.slots_for_length``). Each step takes one action per UAV:
a move, or ``STOP`` (the UAV stays where it is from then on). A move the grid refuses stops
that UAV where it is (``refused``), and a move that brings ``T_u`` to UAV u's slot cap
stops it there (``forced``); the actions of a stopped UAV change nothing (its mask allows
only ``STOP``). When every UAV has stopped, the batch is served by the whole fleet at the
stopped positions and the episode ends with

    L = S(q_1, ..., q_U) + eps sum_u T_u E_u,

``S`` the assignment method ``assign`` (default ``best``, certified) at the positions,
re-evaluated by the model (``certified_objective``), the flight term
``fleet_stop.fleet_flight_cost``: the value ``uavfog mission`` reports for these stops.
UAVs with the same start are exchangeable (``fleet_stop`` "Symmetric UAVs"): the batch is
solved at the canonical order of their positions, the one the certified placement solves,
which leaves ``S*`` and the flight sum unchanged.

The certificate is ``fleet_stop.solve`` with ``best`` and ``solver_seed``: ``L_glob``, its
``lower_bound``, the episode's ``gap`` and ``certified_gap``. Why no policy returns more than
``-L_glob`` and one returns exactly that: docs/envs.md "Why no fleet policy beats L_glob".
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from formulations.core.errors import InputError
from formulations.core.scenario import MAX_UAV, preset_params, target_md
from formulations.mission import fleet_stop, global_stop
from formulations.mission import run as mission
from formulations.mission.request import resolve_mission
from formulations.mission.search import certified_objective
from formulations.mission.tdo import slot_solver
from uavfog.envs.rules import UavfogEnv, check_render_mode, checked_count, serving_method
from uavfog.envs.stop import (
    CERTIFIED,
    STOP,
    default_slot_cap,
    gaps,
    observation_space,
    occupancy_patches,
    static_observation,
)
from uavfog.envs.world import MOVE_CELLS, MOVES, Caches, episode_scenario, move_table, scenario_spec

#: The reward modes: ``-L`` at the end, or the fleet's flight term as it is flown and ``-S`` at the end.
REWARDS = ("sparse", "flight")
#: The default fleet size.
DEFAULT_UAVS = 2


def agent_names(n_uav: int) -> list[str]:
    return [f"uav_{u}" for u in range(n_uav)]


class FleetMission:
    """One fleet episode's state and rules (module doc), shared by both environments.
    ``step`` takes the checked actions (U,) and returns ``(team reward, done, info)``."""

    def __init__(self, *, n_uav: int = DEFAULT_UAVS, preset: str = "small", overrides: dict | None = None,
                 link_model: str | None = None, md_layout: str | None = None, flight_model: str | None = None,
                 assign: str = CERTIFIED, certificate: bool = True, reward: str = "sparse", slot_cap: int | None = None,
                 patch_radius: int = 2, work_map: int = 8, solver_seed: int = 0):
        self.n_uav = checked_count("n_uav", n_uav, 1)
        if self.n_uav > MAX_UAV:
            raise InputError(f"n_uav: must be an integer in 1..{MAX_UAV}, got {n_uav!r}")
        if reward not in REWARDS:
            raise InputError(f"reward: must be one of {REWARDS}, got {reward!r}")
        serving_method(assign)
        self.base = {"preset": preset, "overrides": overrides, "link_model": link_model, "md_layout": md_layout,
                     "flight_model": flight_model}
        preset_params(*scenario_spec(self.base, None))  # bad presets and overrides fail here, not at reset
        self.assign, self.certificate, self.reward_mode, self.solver_seed = assign, certificate, reward, solver_seed
        self.slot_cap = None if slot_cap is None else checked_count("slot_cap", slot_cap, 1)
        self.patch_radius = checked_count("patch_radius", patch_radius, 0)
        self.work_map = checked_count("work_map", work_map, 1)
        self.caches = Caches()
        self.agent_space = observation_space(self.patch_radius, self.work_map)
        low = np.concatenate([self.agent_space.low, np.zeros(3 * self.n_uav, dtype=np.float32)])
        self.observation_space = spaces.Box(low=low, high=np.ones_like(low), dtype=np.float32)
        self.scenario = None

    # -- episode --------------------------------------------------------------------------

    def start(self, rng: np.random.Generator, options: dict | None) -> None:
        scenario = episode_scenario(rng, self.base, options, n_uav=self.n_uav)
        self.scenario = scenario
        self._cache = self.caches.get(scenario)
        t = self.tables()
        U = self.n_uav
        self._cells = np.array([f.start_cell for f in t["fields"]], dtype=np.int64)
        self._flown = np.zeros(U)
        self._moved = np.zeros(U, dtype=bool)
        self._slots = np.zeros(U, dtype=np.int64)
        self.stopped = np.zeros(U, dtype=bool)
        self._refused = np.zeros(U, dtype=bool)
        self._forced = np.zeros(U, dtype=bool)
        self._paid = 0.0

    def tables(self) -> dict:
        """The per-scenario tables: each UAV's flight field (from its start), lead
        ``|q0_u - c0_u|`` and slot cap; the move masks, patches, target and static observation."""
        tables = self._cache.tables
        if "fleet" not in tables:
            scen, grid = self.scenario, self.scenario.grid
            fields = [global_stop.flight_field(scen, np.asarray(q0, dtype=float)) for q0 in scen.uav_starts]
            allowed = move_table(grid.blocked)
            tables["fleet"] = {
                "fields": fields,
                "lead": np.array([np.hypot(*(q0 - grid.centre(np.array(f.start_cell)))) for q0, f in zip(scen.uav_starts, fields)]),
                "cap": np.array([self.slot_cap if self.slot_cap is not None else default_slot_cap(scen, f) for f in fields]),
                "masks": np.concatenate([allowed, np.ones(allowed.shape[:2] + (1,), dtype=bool)], axis=-1).astype(np.int8),
                "patches": occupancy_patches(grid.blocked, self.patch_radius),
                "target": scen.mds[target_md(scen)],
                "static": static_observation(scen, self.patch_radius, self.work_map),
                "classes": fleet_stop.symmetric_classes(scen),
                "solve_at": slot_solver(self.assign, scen, seed=self.solver_seed),
            }
        return tables["fleet"]

    def step(self, actions: np.ndarray) -> tuple[float, bool, dict]:
        """Every flying UAV's action (module doc); ``actions[u]`` of a stopped UAV is ignored."""
        t, p = self.tables(), self.scenario.params
        for u in np.flatnonzero(~self.stopped):
            a = int(actions[u])
            x, y = self._cells[u]
            if a == STOP:
                self.stopped[u] = True
            elif not t["masks"][x, y, a]:
                self.stopped[u] = self._refused[u] = True
            else:
                self._cells[u] += MOVES[a]
                self._flown[u] += MOVE_CELLS[a]
                self._moved[u] = True
                length = t["lead"][u] + self.scenario.grid.cell * self._flown[u]
                self._slots[u] = int(global_stop.slots_for_length(length, p.v_max, p.L))
                if self._slots[u] >= t["cap"][u]:
                    self.stopped[u] = self._forced[u] = True
        if self.stopped.all():
            info = self.outcome()
            return self._pay(info["L"]), True, info
        return self._pay(self.cost_so_far()), False, {}

    def action_mask(self) -> np.ndarray:
        """(U, 9) int8: each UAV's allowed moves and "stop"; a stopped UAV allows only "stop"."""
        masks = self.tables()["masks"][self._cells[:, 0], self._cells[:, 1]].copy()
        masks[self.stopped, :STOP] = 0
        return masks

    @property
    def positions(self) -> np.ndarray:
        """(U, 2) m: each UAV's ``q0_u`` before its first move, then its cell's centre."""
        centres = self.scenario.grid.centre(self._cells)
        return np.where(self._moved[:, None], centres, np.asarray(self.scenario.uav_starts, dtype=float))

    @property
    def indices(self) -> tuple:
        """Each UAV's candidate index as ``fleet_stop`` numbers them (``START`` at ``q0_u``)."""
        h = self.scenario.grid.height
        return tuple(int(x * h + y) if m else fleet_stop.START for (x, y), m in zip(self._cells, self._moved))

    @property
    def max_steps(self) -> int:
        """No episode of this scenario has more steps: while a UAV flies, each step adds at
        least one cell side to its flown length, and the move that brings ``T_u`` to its cap
        stops it."""
        t = self.tables()
        p = self.scenario.params
        return int(math.ceil(t["cap"].max() * p.v_max * p.L / self.scenario.grid.cell)) + 1

    # -- the end of an episode --------------------------------------------------------------

    def outcome(self) -> dict:
        """``L`` at the stopped positions and, with ``certificate``, the certified placement."""
        scen = self.scenario
        S, status = self.batch_cost()
        flights = fleet_stop.fleet_flight_cost(scen, self._slots)
        L = S + flights
        cells = np.where(self._moved[:, None], self._cells, -1)
        info = {"L": L, "S": S, "flight_energy": flights, "t_stops": self._slots.copy(), "stops": self.positions,
                "stop_cells": cells.astype(np.int64), "assign": self.assign, "assign_status": status,
                "refused_stops": self._refused.copy(), "forced_stops": self._forced.copy(),
                "scenario_seed": -1 if scen.seed is None else int(scen.seed)}
        if self.certificate:
            glob = self.certificate_of_scenario()
            info.update(gaps(L, glob.L, glob.lower_bound))
            info.update(glob_stops=glob.at, glob_t_stops=np.array([s["slots"] for s in glob.stops], dtype=np.int64),
                        glob_stop_cells=np.array([s["cell"] if s["cell"] is not None else (-1, -1) for s in glob.stops],
                                                 dtype=np.int64),
                        certificate_status=glob.status)
        return info

    def batch_cost(self) -> tuple[float, str]:
        """``S`` at the stopped positions in the canonical order of ``canonical_order`` and
        its status (cached per scenario and index tuple)."""
        order = canonical_order(self.indices, self.tables()["classes"])
        key = (self.assign, tuple(self.indices[u] for u in order))
        if key not in self._cache.solves:
            at = self.positions[order]
            res = self.tables()["solve_at"](at)
            self._cache.solves[key] = (float(certified_objective(self.scenario, res, at)), res.status)
        return self._cache.solves[key]

    def cost_so_far(self) -> float:
        """What the reward mode has charged by now: nothing (``sparse``) or the fleet's flight
        term ``eps sum_u T_u E_u`` (``flight``)."""
        return 0.0 if self.reward_mode == "sparse" else fleet_stop.fleet_flight_cost(self.scenario, self._slots)

    def _pay(self, cost: float) -> float:
        """The reward that brings the charge from what was paid to ``cost`` (the rewards of an
        episode add up to minus its final ``L``)."""
        reward, self._paid = self._paid - cost, cost
        return reward

    def certificate_of_scenario(self) -> fleet_stop.FleetStopResult:
        """The certified placement of the episode's scenario (computed once per scenario)."""
        if self._cache.certificate is None:
            request = resolve_mission(self.scenario, "global", assign=CERTIFIED, seed=self.solver_seed)
            self._cache.certificate = mission.fly_fleet(request)
        return self._cache.certificate

    # -- observations ---------------------------------------------------------------------

    def observation(self, u: int) -> np.ndarray:
        """UAV u's observation: ``Stop-v0``'s for u, then every UAV's position / S and whether
        it has stopped."""
        t, S = self.tables(), self.scenario.params.S
        q = self.positions
        own = t["static"].copy()
        own[0], own[1] = q[u] / S
        own[2] = min(self._slots[u] / t["cap"][u], 1.0)
        own[4:6] = np.clip((t["target"] - q[u]) / S, -1.0, 1.0)
        x, y = self._cells[u]
        own[6:6 + t["patches"].shape[-1]] = t["patches"][x, y]
        fleet = np.concatenate([(q / S).ravel(), self.stopped.astype(np.float32)])
        return np.concatenate([own, np.clip(fleet, 0.0, 1.0)]).astype(np.float32)

    def uav_info(self, u: int) -> dict:
        return {"action_mask": self.action_mask()[u], "elapsed_slots": int(self._slots[u]), "stopped": bool(self.stopped[u]),
                "refused": bool(self._refused[u])}


def canonical_order(indices: tuple, classes: list[list[int]]) -> list[int]:
    """``order[u]``: the UAV whose position goes to place u, sorting the candidate indices
    within each class of symmetric UAVs (``fleet_stop`` "Symmetric UAVs")."""
    order = list(range(len(indices)))
    for c in classes:
        for place, u in zip(c, sorted(c, key=lambda v: indices[v])):
            order[place] = u
    return order


class MissionView:
    """What both fleet environments read from their ``FleetMission`` (``self.mission``)."""

    mission: FleetMission

    @property
    def scenario(self):
        return self.mission.scenario

    @property
    def max_steps(self) -> int:
        return self.mission.max_steps

    def state(self) -> np.ndarray:
        """The global state: every UAV's observation, concatenated (``Fleet-v0``'s observation)."""
        return np.concatenate([self.mission.observation(u) for u in range(self.mission.n_uav)])


class FleetEnv(MissionView, UavfogEnv):
    """``uavfog/Fleet-v0``: the fleet mission (module doc) for one centralised agent: action
    ``MultiDiscrete([9] * U)``, one entry per UAV; observation the UAVs' observations of
    ``uavfog.envs.fleet_v0`` concatenated; reward the team's. Keywords: ``FleetMission``'s
    and ``render_mode`` (None only)."""

    metadata = {"render_modes": []}

    def __init__(self, *, render_mode: str | None = None, **options):
        check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.mission = FleetMission(**options)
        U = self.mission.n_uav
        self.action_space = spaces.MultiDiscrete(np.full(U, STOP + 1, dtype=np.int64))
        space = self.mission.observation_space
        self.observation_space = spaces.Box(low=np.tile(space.low, U), high=np.tile(space.high, U), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.mission.start(self.np_random, options)
        return self._observation(), self._info()

    def step(self, action):
        actions = self.checked(action)
        reward, done, end = self.mission.step(actions)
        return self._observation(), reward, done, False, {**self._info(), **end}

    def action_mask(self) -> np.ndarray:
        return self.mission.action_mask()

    def _observation(self) -> np.ndarray:
        return self.state()

    def _info(self) -> dict:
        m = self.mission
        return {"action_mask": m.action_mask(), "elapsed_slots": m._slots.copy(), "stopped": m.stopped.copy()}

