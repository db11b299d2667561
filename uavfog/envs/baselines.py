"""Baseline policies of ``uavfog/Stop-v0`` (docs/envs.md "Baselines"), each ``policy(env)``
returning an object with ``act(obs, info) -> action`` (``RandomPolicy(rng)`` instead takes
the generator) for the episode that ``env`` has just
reset (``env`` unwrapped, or any wrapper of a ``StopEnv``).

- ``RandomPolicy``: uniform over the actions ``info["action_mask"]`` allows (stop included);
- ``target_policy``: the paper's CA mission on the grid: fly a shortest grid path to the cell
  of the target MD (docs/model.md section 7) and stop there;
- ``tdo_policy``: the paper's TDO with the certified assignment: the stop search on the
  straight segment to the target (the mission straight + ``best`` + search) gives
  the stop point ``q(t*)``; stop at once when ``t* = 0``, else fly a shortest grid path to
  the reachable free cell nearest ``q(t*)`` (the straight segment ignores obstacles, so
  ``q(t*)`` may lie in a blocked cell) and stop there;
- ``stop_at_once``: serve the batch from the start ``q0``.

Fleet baselines (``uavfog/Fleet-v0`` and ``uavfog.envs.fleet_v0``; ``fleet_policy(env,
kind)``, actions (U,) from ``act(info)``): each UAV flies a shortest grid path to a cell of
its own and stops there, or stops at once. ``kind``: ``stay`` (every UAV stops at once),
``kmeans`` and ``tdo`` (the fleet missions of ``formulations.mission.fleet_missions`` with
their default assignment methods and ``solver_seed``: the k-means cells; each UAV's TDO
stop point, stop at once at ``t* = 0``, else its reachable free cell nearest the point),
``global`` (the certified placement's cells). ``FleetRandomPolicy``: each UAV uniform over
its allowed actions. A goal that is the UAV's start cell is served from ``q0`` (a grid path
cannot end at the start cell's centre without leaving it: docs/envs.md).
"""

from __future__ import annotations

import numpy as np

from formulations.core.scenario import target_md
from formulations.mission import fleet_missions
from formulations.mission import run as mission
from formulations.mission.request import STRAIGHT, MissionSpec, resolve_mission
from formulations.paths.exact import octile_distances, octile_path
from uavfog.envs.stop import STOP
from uavfog.envs.world import MOVES


class RandomPolicy:
    """Uniform over the allowed actions (``info["action_mask"]``), from ``rng``."""

    def __init__(self, rng):
        self.rng = rng

    def act(self, obs, info) -> int:
        return int(self.rng.choice(np.flatnonzero(info["action_mask"])))


class PathPolicy:
    """Follow a list of grid cells from the UAV's start cell, then stop."""

    def __init__(self, cells):
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        steps = np.diff(cells, axis=0)
        self.actions = [int(np.flatnonzero((MOVES == s).all(axis=1))[0]) for s in steps] + [STOP]
        self.k = 0

    def act(self, obs, info) -> int:
        self.k += 1
        return self.actions[self.k - 1]


def path_to(env, goal_cell) -> PathPolicy:
    """The policy flying a shortest grid path from the start cell to ``goal_cell`` and stopping."""
    start = np.array(env.unwrapped._cell0)
    goal = np.asarray(goal_cell, dtype=np.int64)
    if np.array_equal(start, goal):
        return PathPolicy(start[None])
    return PathPolicy(octile_path(env.unwrapped.scenario.grid, tuple(start.tolist()), tuple(goal.tolist())))


def nearest_reachable_cell(env, point) -> np.ndarray:
    """The reachable free cell whose centre is nearest ``point`` (ties: lowest index)."""
    scen = env.unwrapped.scenario
    grid = scen.grid
    reach = np.isfinite(octile_distances(grid, [env.unwrapped._cell0])[0])
    cells = np.argwhere(reach)
    d = np.hypot(*(grid.centre(cells) - np.asarray(point)).T)
    return cells[int(np.argmin(d))]


def target_policy(env) -> PathPolicy:
    """To the target MD's cell (module doc)."""
    scen = env.unwrapped.scenario
    return path_to(env, nearest_reachable_cell(env, scen.mds[target_md(scen)]))


def tdo_policy(env) -> PathPolicy:
    """To the TDO stop with ``best`` (module doc)."""
    base = env.unwrapped
    spec = MissionSpec(planner=STRAIGHT, assign="best", stop="search")
    res = mission.run(resolve_mission(base.scenario, spec, seed=base.solver_seed))
    if res.t_stop == 0:
        return PathPolicy(np.array(base._cell0)[None])
    return path_to(env, nearest_reachable_cell(env, res.stop))


def stop_at_once(env) -> PathPolicy:
    """Serve the batch from ``q0``: "stop" first."""
    return PathPolicy(np.array(env.unwrapped._cell0)[None])


def run_episode(env, make_policy, *, seed=None, options=None) -> dict:
    """One episode of ``make_policy(env)`` after ``env.reset(seed, options)``; the final info."""
    obs, info = env.reset(seed=seed, options=options)
    policy = make_policy(env)
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            return info


class FleetRandomPolicy:
    """Each UAV uniform over the actions its mask allows (``info["action_mask"]``, (U, 9))."""

    def __init__(self, rng):
        self.rng = rng

    def act(self, info) -> np.ndarray:
        return np.array([self.rng.choice(np.flatnonzero(m)) for m in info["action_mask"]], dtype=np.int64)


class FleetPathPolicy:
    """Each UAV follows its list of grid cells from its start cell, then stops."""

    def __init__(self, paths):
        self.policies = [PathPolicy(cells) for cells in paths]
        self.k = 0

    def act(self, info=None) -> np.ndarray:
        self.k += 1
        return np.array([p.actions[min(self.k, len(p.actions)) - 1] for p in self.policies], dtype=np.int64)


def fleet_policy(env, kind: str) -> FleetPathPolicy:
    """The fleet baseline ``kind`` (module doc) for the episode ``env`` has just reset."""
    fleet = env.unwrapped.mission
    scen, fields = fleet.scenario, fleet.tables()["fields"]
    H = scen.grid.height
    if kind == "global":
        goals = [s["cell"] for s in fleet.certificate_of_scenario().stops]
    elif kind == "stay":
        goals = [None] * scen.n_uav
    else:
        res = mission.fly_fleet(resolve_mission(scen, kind, seed=fleet.solver_seed))
        goals = [None if s["slots"] == 0 else s["cell"] if s["cell"] is not None else
                 divmod(fleet_missions.nearest_candidate(scen, f, s["position"]), H) for s, f in zip(res.stops, fields)]
    paths = []
    for f, goal in zip(fields, goals):
        start = tuple(int(v) for v in f.start_cell)
        goal = None if goal is None else tuple(int(v) for v in goal)
        paths.append([start] if goal is None or goal == start else octile_path(scen.grid, start, goal))
    return FleetPathPolicy(paths)
