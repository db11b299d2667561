"""Scenarios: presets, seeded generation (docs/model.md sections 1-2, 9) and the
``uavfog-scenario/1`` JSON format with full validation (docs/interface.md).

Generation draws, from one ``numpy.random.default_rng(seed)`` and in this order:
the obstacle count ``N_o ~ UniformInt[N_o_min, N_o_max]`` and that many distinct cells
(skipped for a Moving AI map); the UAV start, uniform in ``[0, S/2]^2`` until its cell is
free; the MD positions (below); the task counts ``N_j ~ Poisson(lam)``; inputs
``s ~ Exp(s_mean)``; outputs ``o ~ Exp(o_mean)``; and the weight ``eps ~ U[eps_min, eps_max]``
(drawn even when ``eps`` is given, so fixing the weight never changes the world). Work is
``c = cycles_per_bit * s``.

MD positions by ``md_layout`` (docs/model.md section 1):

- ``uniform``: each MD in turn, a point uniform in ``[0, S]^2`` (one ``uniform(size=2)``
  draw) until its cell is free;
- ``clustered`` (a Thomas process): first all ``cluster_parents`` parents, uniform in
  ``[0, S]^2`` (one ``uniform(size=(n, 2))`` draw; parents may lie in obstacles); then each
  MD in turn: its parent ``integers(n)``, then ``parent + normal(0, cluster_sigma, size=2)``
  until the point lies in ``[0, S)^2`` and in a free cell (the parent is kept on redraws).

Files written before ``flight_model``, the rotary constants, ``md_layout``,
``cluster_parents`` and ``cluster_sigma`` existed lack those keys; they load with the
defaults of ``Params`` (``OPTIONAL_PARAMS``), which is what they were generated with.
"""

from __future__ import annotations

import json
import math
from dataclasses import fields
from pathlib import Path

import numpy as np

from formulations.core.errors import InputError
from formulations.core.grid import Grid, grid_from_cells, load_movingai
from formulations.core.model import FLIGHT_MODELS, LINK_MODELS, MD_LAYOUTS, Params, Scenario, is_number

FORMAT = "uavfog-scenario/1"

#: The effective mass ``M`` (kg) of the presets: break-even calibration of docs/model.md
#: section 7 by ``scripts/calibrate_mass.py``, run 2026-12-16 over paper seeds
#: 0..199 with the exact method at the start and at the target of the straight path:
#: median G = S*(q(0)) - S*(q(T_end)) = 2.60875 / median eps T_end 0.5 L v_max^2 = 12101.4,
#: bootstrap 90 % interval [1.702e-4, 2.491e-4] kg; 1.17e4 batches per flight under rotary.
#: (The earlier rule, median flight energy = median all-local cost, gave 0.00428403.)
CALIBRATED_M = 0.000215574

PRESETS: dict[str, Params] = {
    "paper": Params(M=CALIBRATED_M),
    "small": Params(S=2000.0, K=3, lam=1.0, G=20, N_o_min=60, N_o_max=60, M=CALIBRATED_M),
}

_INT_PARAMS = {"G", "K", "N_o_min", "N_o_max", "cluster_parents"}
#: String parameters and their accepted values.
_STR_PARAMS = {"link_model": LINK_MODELS, "flight_model": FLIGHT_MODELS, "md_layout": MD_LAYOUTS}
#: Parameters a scenario file may lack (added after ``uavfog-scenario/1`` files were first
#: written); a missing one takes the ``Params`` default (module doc).
OPTIONAL_PARAMS = frozenset({"flight_model", "P0", "P_i", "U_tip", "v0_hover", "d0", "rho_air", "rotor_solidity",
                             "rotor_area", "md_layout", "cluster_parents", "cluster_sigma"})
#: Parameters that must be > 0; every other number must be >= 0 unless listed in _ANY_SIGN.
_POSITIVE = {
    "S", "G", "h", "N_c", "B", "beta0", "R_comm", "p_md_min", "p_md_max", "p_uav_min", "p_uav_max",
    "f_md_min", "f_md_max", "f_uav_min", "f_uav_max", "F_U", "f_dc", "kappa_md", "kappa_uav",
    "R_b", "P_b", "C_min", "C_max", "s_mean", "o_mean", "cycles_per_bit", "v_max", "L",
    "U_tip", "v0_hover", "cluster_parents", "cluster_sigma",
}
_ANY_SIGN = {"N0_dBm_Hz"}
_ORDERED = [("p_md_min", "p_md_max"), ("p_uav_min", "p_uav_max"), ("f_md_min", "f_md_max"),
            ("f_uav_min", "f_uav_max"), ("C_min", "C_max"), ("N_o_min", "N_o_max"), ("eps_min", "eps_max")]


def preset_params(preset: str, overrides: dict | None = None) -> Params:
    """The parameters of a preset, with ``overrides`` (name -> value) applied and checked."""
    if preset not in PRESETS:
        raise InputError(f"--preset: unknown preset {preset!r} (expected one of {', '.join(PRESETS)})")
    values = {f.name: getattr(PRESETS[preset], f.name) for f in fields(Params)}
    for key, value in (overrides or {}).items():
        if key not in values:
            raise InputError(f"--set: unknown parameter {key!r}")
        values[key] = value
    return _params_from_dict(values, "--set")


def parse_set_option(items) -> dict:
    """Parse ``--set key=value`` items; values are JSON literals or bare strings."""
    out = {}
    for item in items or ():
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise InputError(f"--set: expected key=value, got {item!r}")
        try:
            out[key] = json.loads(raw)
        except json.JSONDecodeError:
            out[key] = raw
    return out


def generate(params: Params, seed: int | None, *, preset: str = "custom", grid: Grid | None = None, eps: float | None = None) -> Scenario:
    """Draw a scenario (docs/model.md sections 1-2) from ``default_rng(seed)``; see the module doc.

    ``grid``: use this obstacle grid (a Moving AI map, ``params.G`` must equal its side)
    instead of drawing obstacles. ``eps``: fix the weight instead of using the draw.
    """
    rng = np.random.default_rng(seed)
    G, S = params.G, params.S
    if grid is None:
        n_obstacles = int(rng.integers(params.N_o_min, params.N_o_max + 1))
        if n_obstacles > G * G:
            raise InputError(f"params.N_o_max: {params.N_o_max} obstacles do not fit in a {G}x{G} grid")
        flat = rng.choice(G * G, size=n_obstacles, replace=False)
        grid = grid_from_cells(G, G, np.stack([flat // G, flat % G], axis=1), params.a)
    if grid.n_free == 0:
        raise InputError("grid: every cell is blocked")
    uav_start = _draw_free_point(rng, grid, S / 2)
    mds = _draw_mds(rng, grid, params)
    counts = rng.poisson(params.lam, size=params.K)
    task_md = np.repeat(np.arange(params.K), counts)
    s = rng.exponential(params.s_mean, size=len(task_md))
    o = rng.exponential(params.o_mean, size=len(task_md))
    drawn_eps = float(rng.uniform(params.eps_min, params.eps_max))
    params = params.with_(eps=drawn_eps if eps is None else float(eps))
    return Scenario(params=params, grid=grid, mds=mds, uav_start=uav_start, task_md=task_md,
                    s=s, o=o, c=params.cycles_per_bit * s, preset=preset, seed=seed)


def _draw_free_point(rng: np.random.Generator, grid: Grid, side: float, max_tries: int = 100_000) -> np.ndarray:
    """A uniform point of ``[0, side]^2`` whose cell is free (rejection sampling)."""
    for _ in range(max_tries):
        point = rng.uniform(0.0, side, size=2)
        if grid.is_free(grid.cell_of(point)):
            return point
    raise InputError(f"grid: no free cell found in [0, {side:g}]^2 after {max_tries} draws")


def _draw_mds(rng: np.random.Generator, grid: Grid, params: Params) -> np.ndarray:
    """The K MD positions by ``params.md_layout`` (module doc: the draw order)."""
    S = params.S
    if params.md_layout == "uniform":
        return np.array([_draw_free_point(rng, grid, S) for _ in range(params.K)]).reshape(-1, 2)
    parents = rng.uniform(0.0, S, size=(params.cluster_parents, 2))
    return np.array([_draw_near(rng, grid, parents[rng.integers(params.cluster_parents)], params.cluster_sigma, S)
                     for _ in range(params.K)]).reshape(-1, 2)


def _draw_near(rng: np.random.Generator, grid: Grid, centre: np.ndarray, sigma: float, side: float,
               max_tries: int = 100_000) -> np.ndarray:
    """``centre + N(0, sigma^2 I)`` redrawn until inside ``[0, side)^2`` and in a free cell."""
    for _ in range(max_tries):
        point = centre + rng.normal(0.0, sigma, size=2)
        if np.all((point >= 0.0) & (point < side)) and grid.is_free(grid.cell_of(point)):
            return point
    raise InputError(f"params.cluster_sigma: no free cell found near parent {centre.tolist()} after {max_tries} draws")


def scenario_from_map(map_path: str | Path, params: Params, seed: int | None, *, eps: float | None = None) -> Scenario:
    """A scenario whose obstacle grid is a Moving AI map (square, side G = map width)."""
    m = load_movingai(map_path)
    if m.width != m.height:
        raise InputError(f"{map_path}: map must be square to be a scenario grid, got {m.width}x{m.height}")
    params = params.with_(G=m.width)
    grid = Grid(m.blocked, params.a)
    return generate(params, seed, preset=f"map:{Path(map_path).name}", grid=grid, eps=eps)


def target_md(scenario: Scenario) -> int:
    """The mission's target MD: the largest total work ``sum_i c_ij`` (docs/model.md section 7).

    Ties go to the lowest index; a batch without tasks has no target (``InputError``).
    """
    if scenario.n_tasks == 0:
        raise InputError("tasks: the batch is empty, so there is no target MD")
    work = np.bincount(scenario.task_md, weights=scenario.c, minlength=scenario.K)
    return int(np.argmax(work))


# ---------------------------------------------------------------------------------------
# JSON
# ---------------------------------------------------------------------------------------


def to_json_dict(scenario: Scenario) -> dict:
    """The ``uavfog-scenario/1`` object (docs/interface.md)."""
    obstacles = np.argwhere(scenario.grid.blocked)
    return {
        "format": FORMAT,
        "preset": scenario.preset,
        "seed": scenario.seed,
        "params": {f.name: getattr(scenario.params, f.name) for f in fields(Params)},
        "obstacles": obstacles.tolist(),
        "mds": scenario.mds.tolist(),
        "uav_start": scenario.uav_start.tolist(),
        "tasks": [{"md": int(j), "s": float(s), "o": float(o), "c": float(c)}
                  for j, s, o, c in zip(scenario.task_md, scenario.s, scenario.o, scenario.c)],
    }


def dumps(scenario: Scenario) -> str:
    """Deterministic text: one top-level key per line, compact values (same scenario, same bytes)."""
    obj = to_json_dict(scenario)
    body = ",\n".join(f" {json.dumps(k)}: {json.dumps(v, separators=(',', ':'), allow_nan=False)}" for k, v in obj.items())
    return "{\n" + body + "\n}\n"


def save(scenario: Scenario, path: str | Path) -> None:
    try:
        Path(path).write_text(dumps(scenario))
    except OSError as exc:
        raise InputError(f"{path}: cannot write scenario: {exc.strerror}") from None


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file; every problem is an ``InputError`` naming the field."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"{path}: cannot read scenario: {exc.strerror or exc}") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON: {exc.msg} at line {exc.lineno}") from None
    except ValueError as exc:
        raise InputError(f"{path}: not valid JSON: {exc}") from None
    try:
        return from_json_dict(obj)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def from_json_dict(obj) -> Scenario:
    """Validate a ``uavfog-scenario/1`` object: presence, type, range and consistency."""
    if not isinstance(obj, dict):
        raise InputError("top level: expected a JSON object")
    for key in ("format", "preset", "seed", "params", "obstacles", "mds", "uav_start", "tasks"):
        if key not in obj:
            raise InputError(f"{key}: missing field")
    if obj["format"] != FORMAT:
        raise InputError(f"format: expected {FORMAT!r}, got {obj['format']!r}")
    if not isinstance(obj["preset"], str):
        raise InputError("preset: must be a string")
    seed = obj["seed"]
    if seed is not None and not _is_int(seed):
        raise InputError("seed: must be an integer or null")
    if not isinstance(obj["params"], dict):
        raise InputError("params: must be an object")
    params = _params_from_dict(obj["params"], "params", require_all=True)
    G, S, a = params.G, params.S, params.a
    grid = grid_from_cells(G, G, _obstacle_cells(obj["obstacles"], G), a)
    mds = _points(obj["mds"], "mds", S)
    if len(mds) != params.K:
        raise InputError(f"mds: {len(mds)} MDs listed but params.K = {params.K}")
    start = _point(obj["uav_start"], "uav_start", S)
    _require_free(grid, start[None], "uav_start")
    _require_free(grid, mds, "mds")
    task_md, s, o, c = _tasks(obj["tasks"], params.K)
    return Scenario(params=params, grid=grid, mds=mds, uav_start=start, task_md=task_md, s=s, o=o, c=c,
                    preset=obj["preset"], seed=seed)


def _params_from_dict(values: dict, where: str, *, require_all: bool = False) -> Params:
    names = Params.names()
    for key in values:
        if key not in names:
            raise InputError(f"{where}.{key}: unknown parameter")
    if require_all:
        for key in names:
            if key not in values and key not in OPTIONAL_PARAMS:
                raise InputError(f"{where}.{key}: missing parameter")
    checked = {key: _check_param(key, values[key], f"{where}.{key}") for key in values}
    for lo, hi in _ORDERED:
        if lo in checked and hi in checked and checked[lo] > checked[hi]:
            raise InputError(f"{where}.{lo}: {checked[lo]} exceeds {hi} = {checked[hi]}")
    params = Params(**checked)
    if params.N_o_max > params.G**2:
        raise InputError(f"{where}.N_o_max: {params.N_o_max} obstacles do not fit in a {params.G}x{params.G} grid")
    return params


def _check_param(key: str, value, where: str):
    if key in _STR_PARAMS:
        if not isinstance(value, str) or value not in _STR_PARAMS[key]:
            raise InputError(f"{where}: must be one of {', '.join(_STR_PARAMS[key])}, got {value!r}")
        return value
    if key in _INT_PARAMS:
        if not _is_int(value):
            raise InputError(f"{where}: must be an integer, got {value!r}")
        value = int(value)
    elif not is_number(value) or not math.isfinite(value):
        raise InputError(f"{where}: must be a finite number, got {value!r}")
    if key in _POSITIVE and not value > 0:
        raise InputError(f"{where}: must be > 0, got {value!r}")
    if key not in _ANY_SIGN and value < 0:
        raise InputError(f"{where}: must be >= 0, got {value!r}")
    return float(value) if key not in _INT_PARAMS else value


def _is_int(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _obstacle_cells(value, G: int) -> np.ndarray:
    if not isinstance(value, list):
        raise InputError("obstacles: must be a list of [col, row] pairs")
    for k, cell in enumerate(value):
        if not (isinstance(cell, list) and len(cell) == 2 and all(_is_int(v) for v in cell)):
            raise InputError(f"obstacles[{k}]: must be a pair of integers [col, row]")
        if not all(0 <= v < G for v in cell):
            raise InputError(f"obstacles[{k}]: cell {cell} outside the {G}x{G} grid")
    cells = np.array(value, dtype=np.int64).reshape(-1, 2)
    if len(np.unique(cells, axis=0)) != len(cells):
        raise InputError("obstacles: a cell is listed twice")
    return cells


def _point(value, where: str, S: float) -> np.ndarray:
    if not (isinstance(value, list) and len(value) == 2 and all(is_number(v) for v in value)):
        raise InputError(f"{where}: must be a pair of numbers [x, y] in metres")
    if not all(math.isfinite(v) and 0 <= v < S for v in value):
        raise InputError(f"{where}: point {value} outside the area [0, {S:g})^2")
    return np.array(value, dtype=float)


def _points(value, where: str, S: float) -> np.ndarray:
    if not isinstance(value, list):
        raise InputError(f"{where}: must be a list of [x, y] points")
    return np.array([_point(v, f"{where}[{k}]", S) for k, v in enumerate(value)], dtype=float).reshape(-1, 2)


def _require_free(grid: Grid, points: np.ndarray, where: str) -> None:
    free = grid.is_free(grid.cell_of(points))
    if not np.all(free):
        k = int(np.flatnonzero(~free)[0])
        label = where if where == "uav_start" else f"{where}[{k}]"
        raise InputError(f"{label}: point {points[k].tolist()} lies in an obstacle cell")


def _tasks(value, K: int):
    if not isinstance(value, list):
        raise InputError("tasks: must be a list of task objects")
    rows = []
    for k, task in enumerate(value):
        where = f"tasks[{k}]"
        if not isinstance(task, dict):
            raise InputError(f"{where}: must be an object with md, s, o, c")
        for key in ("md", "s", "o", "c"):
            if key not in task:
                raise InputError(f"{where}.{key}: missing field")
        if not _is_int(task["md"]):
            raise InputError(f"{where}.md: must be an integer MD index")
        if not 0 <= task["md"] < K:
            raise InputError(f"{where}.md: MD {task['md']} does not exist (K = {K})")
        for key in ("s", "o", "c"):
            v = task[key]
            if not is_number(v) or not math.isfinite(v):
                raise InputError(f"{where}.{key}: must be a finite number")
            if key != "o" and not v > 0:
                raise InputError(f"{where}.{key}: must be > 0, got {v}")
            if key == "o" and v < 0:
                raise InputError(f"{where}.o: must be >= 0, got {v}")
        rows.append((task["md"], float(task["s"]), float(task["o"]), float(task["c"])))
    arr = np.array(rows, dtype=float).reshape(-1, 4)
    return arr[:, 0].astype(np.int64), arr[:, 1], arr[:, 2], arr[:, 3]
