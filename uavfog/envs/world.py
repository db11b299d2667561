"""What both environments share (docs/envs.md): drawing an episode's scenario (or taking
one from a fixed pool of training scenarios), the grid's move table, and the per-scenario
cache of the solves the model makes and of the environments' tables.

Scenarios are the project's (``formulations.core.scenario.generate``, docs/model.md
sections 1-2): an episode draws one ``scenario_seed`` from the environment's
``np_random`` and generates the scenario of that seed, so ``uavfog scenario --preset P
--seed <scenario_seed>`` writes the same scenario to a file. Seeds whose batch does not fit
the environment (empty, or more tasks than ``Assign-v0`` can observe) are skipped by drawing
the next seed.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from formulations.core.errors import InputError
from formulations.core.model import Scenario
from formulations.core.scenario import PRESETS, content_hash, generate, preset_params

#: The eight grid moves (dx, dy) of docs/model.md section 6, counter-clockwise from east;
#: action 8 of ``Stop-v0`` is "stop".
MOVES = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)], dtype=np.int64)
#: Length of each move in cells.
MOVE_CELLS = np.hypot(MOVES[:, 0], MOVES[:, 1])
#: Largest scenario seed drawn (scenario seeds are in ``[0, SEED_MAX)``).
SEED_MAX = 2**31 - 1
#: Scenario seeds tried before a reset gives up (a preset whose batches never fit).
MAX_DRAWS = 1000
#: Largest ``scenario_pool``.
MAX_POOL = 100_000
#: The scenario options of both environments (constructor keywords and ``reset`` options).
SCENARIO_KEYS = ("preset", "overrides", "link_model", "md_layout", "flight_model")


#: Every key ``reset(options=...)`` accepts: the scenario options, a seed, or a scenario.
RESET_KEYS = SCENARIO_KEYS + ("scenario_seed", "scenario")


def scenario_spec(base: dict, options: dict | None) -> tuple[str, dict]:
    """The preset and the parameter overrides of an episode: the environment's ``base``
    (constructor) values updated by ``options`` (``reset``); ``link_model``, ``md_layout`` and
    ``flight_model`` are shorthands for overrides of those parameters."""
    unknown = sorted(set(options or {}) - set(RESET_KEYS))
    if unknown:
        raise InputError(f"reset options: unknown key {unknown[0]!r} (expected one of {', '.join(RESET_KEYS)})")
    merged = {**base, **{k: v for k, v in (options or {}).items() if k in SCENARIO_KEYS}}
    preset = merged.get("preset") or "small"
    if preset not in PRESETS:
        raise InputError(f"preset: unknown preset {preset!r} (expected one of {', '.join(PRESETS)})")
    overrides = dict(merged.get("overrides") or {})
    for key in ("link_model", "md_layout", "flight_model"):
        if merged.get(key) is not None:
            overrides[key] = merged[key]
    return preset, overrides


def episode_scenario(rng: np.random.Generator, base: dict, options: dict | None, *,
                     max_tasks: int | None = None, pool: "ScenarioPool | None" = None, n_uav: int = 1) -> Scenario:
    """The scenario of an episode that ``reset(options=...)`` starts: ``options["scenario"]``
    as is, else that of ``options["scenario_seed"]``, else one of ``pool`` (when given), else
    drawn (``draw_scenario``) from the preset and overrides of ``scenario_spec`` (with
    ``n_uav`` UAVs unless the overrides name their own). A scenario whose fleet is not of
    ``n_uav`` UAVs is an ``InputError``."""
    options = options or {}
    preset, overrides = scenario_spec(base, options)
    if n_uav > 1:
        overrides.setdefault("n_uav", n_uav)
    scenario = options.get("scenario")
    if scenario is None and pool is not None and options.get("scenario_seed") is None:
        scenario = pool.draw(rng, preset, overrides, max_tasks=max_tasks)
    elif scenario is None:
        scenario = draw_scenario(rng, preset, overrides, max_tasks=max_tasks, scenario_seed=options.get("scenario_seed"))
    if scenario.n_uav != n_uav:
        flies = "one UAV" if n_uav == 1 else f"a fleet of {n_uav} UAVs"
        has = "one UAV" if scenario.n_uav == 1 else f"a fleet of {scenario.n_uav}"
        raise InputError(f"params.n_uav: this environment flies {flies}, the scenario has {has}"
                         + (" (uavfog/Fleet-v0 and uavfog.envs.fleet_v0 fly a fleet)" if n_uav == 1 else ""))
    return scenario


def draw_scenario(rng: np.random.Generator, preset: str, overrides: dict, *, max_tasks: int | None = None,
                  scenario_seed: int | None = None) -> Scenario:
    """The episode's scenario: ``scenario_seed`` if given, else the first seed drawn from
    ``rng`` whose batch has between 1 and ``max_tasks`` tasks (module doc)."""
    params = preset_params(preset, overrides)
    if scenario_seed is not None:
        return generate(params, int(scenario_seed), preset=preset)
    for _ in range(MAX_DRAWS):
        scen = generate(params, int(rng.integers(SEED_MAX)), preset=preset)
        if 0 < scen.n_tasks <= (max_tasks if max_tasks is not None else scen.n_tasks):
            return scen
    raise InputError(f"preset {preset}: no batch with 1..{max_tasks} tasks in {MAX_DRAWS} scenario seeds")


def move_table(blocked: np.ndarray) -> np.ndarray:
    """``allowed[x, y, k]``: move k of ``MOVES`` from free cell (x, y) stays on the map, ends
    in a free cell and, if diagonal, cuts no corner (both side cells free; docs/model.md
    section 6). Blocked cells allow nothing."""
    W, H = blocked.shape
    free = np.zeros((W + 2, H + 2), dtype=bool)
    free[1:-1, 1:-1] = ~blocked

    def free_at(dx, dy):
        return free[1 + dx:W + 1 + dx, 1 + dy:H + 1 + dy]

    here = free_at(0, 0)
    allowed = np.zeros((W, H, len(MOVES)), dtype=bool)
    for k, (dx, dy) in enumerate(MOVES.tolist()):
        ok = here & free_at(dx, dy)
        if dx and dy:
            ok &= free_at(dx, 0) & free_at(0, dy)
        allowed[:, :, k] = ok
    return allowed


@dataclass
class ScenarioCache:
    """What one scenario's episodes share, kept across episodes (same scenario, same
    numbers): the certificate (``certificate``), the assignment solves by position
    (``solves``) and the environment's per-scenario tables by name (``tables``)."""

    certificate: object = None
    solves: dict = None
    tables: dict = None

    def __post_init__(self):
        self.solves = {} if self.solves is None else self.solves
        self.tables = {} if self.tables is None else self.tables


class Caches:
    """At most ``size`` scenarios' ``ScenarioCache`` (keyed by the scenario file's hash,
    ``content_hash``, computed once per scenario object), the least recently used dropped first."""

    def __init__(self, size: int = 256):
        self.size, self._items = size, {}
        self._keys = weakref.WeakKeyDictionary()

    def __getstate__(self) -> dict:
        """Picklable (vector wrappers copy environments): the memo of hashes by scenario object
        is left behind and rebuilt."""
        return {"size": self.size, "_items": self._items}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._keys = weakref.WeakKeyDictionary()

    def get(self, scenario: Scenario) -> ScenarioCache:
        key = self._keys.get(scenario)
        if key is None:
            key = self._keys[scenario] = content_hash(scenario)
        item = self._items.pop(key, None) or ScenarioCache()
        self._items[key] = item
        if len(self._items) > self.size:
            self._items.pop(next(iter(self._items)))
        return item


class ScenarioPool:
    """A fixed pool of training scenarios (docs/envs.md "Fast training"): the first ``size``
    scenario seeds from 0 whose batch has 1..``max_tasks`` tasks, each generated once
    (``draw``: one of them, uniformly from the environment's generator)."""

    def __init__(self, size: int):
        if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not 1 <= size <= MAX_POOL:
            raise InputError(f"scenario_pool: must be None or an integer in 1..{MAX_POOL}, got {size!r}")
        self.size = int(size)
        self._scenarios: dict = {}

    def draw(self, rng: np.random.Generator, preset: str, overrides: dict, *, max_tasks: int | None = None) -> Scenario:
        key = (preset, repr(sorted(overrides.items())), max_tasks)
        if key not in self._scenarios:
            self._scenarios[key] = self._fill(preset, overrides, max_tasks)
        pool = self._scenarios[key]
        return pool[int(rng.integers(len(pool)))]

    def _fill(self, preset: str, overrides: dict, max_tasks: int | None) -> list[Scenario]:
        params = preset_params(preset, overrides)
        pool = []
        for seed in range(self.size * MAX_DRAWS):
            scen = generate(params, seed, preset=preset)
            if 0 < scen.n_tasks <= (max_tasks if max_tasks is not None else scen.n_tasks):
                pool.append(scen)
                if len(pool) == self.size:
                    return pool
        raise InputError(f"preset {preset}: fewer than {self.size} batches with 1..{max_tasks} tasks "
                         f"in {self.size * MAX_DRAWS} scenario seeds")
