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
The weight is fixed by ``generate(..., eps=X)``; ``fixed_eps`` merges the two ways a user
fixes it (``--eps X`` and ``--set eps=X``).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from formulations.core.errors import InputError
from formulations.core.jsonfile import load_json
from formulations.core.grid import Grid, grid_from_cells, load_movingai
from formulations.core.links import LINK_MODELS
from formulations.core.model import FLIGHT_MODELS, MD_LAYOUTS, Params, Scenario, is_number
from formulations.core.result import make_rng

FORMAT = "uavfog-scenario/1"
#: Largest grid side G (a 2048^2 grid already takes ~0.3 GB in the planners' move tables).
MAX_G = 2048
#: Largest MD count K.
MAX_K = 100_000
#: Largest expected task count ``K lam`` of a generated batch.
MAX_TASKS = 1_000_000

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

#: Parameters a scenario file may lack (added after ``uavfog-scenario/1`` files were first
#: written); a missing one takes the ``Params`` default (module doc).
OPTIONAL_PARAMS = frozenset({"flight_model", "P0", "P_i", "U_tip", "v0_hover", "d0", "rho_air", "rotor_solidity",
                             "rotor_area", "md_layout", "cluster_parents", "cluster_sigma"})


@dataclass(frozen=True)
class Range:
    """The values one parameter accepts (docs/model.md section 10, "accepted range").

    A number in ``[lo, hi]`` (``lo`` excluded when ``lo_open``), a JSON integer when
    ``integer``, or one of ``choices`` (strings). ``text()`` is the docs' notation.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    integer: bool = False
    choices: tuple[str, ...] = ()

    def check(self, value, where: str):
        """``value`` as the parameter's Python type, or InputError naming ``where`` and the range."""
        if self.choices:
            if value not in self.choices:
                raise InputError(f"{where}: must be one of {', '.join(self.choices)}, got {value!r}")
            return value
        if self.integer and not _is_int(value):
            raise InputError(f"{where}: must be an integer, got {value!r}")
        if not self.integer and not (is_number(value) and math.isfinite(value)):
            raise InputError(f"{where}: must be a finite number, got {value!r}")
        too_low = self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
        if too_low or (self.hi is not None and value > self.hi):
            raise InputError(f"{where}: must be {'an' if self.integer else 'in'} {self.text()}, got {value!r}")
        return int(value) if self.integer else float(value)

    def text(self) -> str:
        """``(0, 1e7]``, ``integer in [1, 2048]``, ``a | b``."""
        if self.choices:
            return " | ".join(f"`{c}`" for c in self.choices)
        interval = f"{'(' if self.lo_open else '['}{_num_text(self.lo)}, {_num_text(self.hi)}]"
        return f"integer in {interval}" if self.integer else interval


def _num_text(v: float | None) -> str:
    """A bound as the docs write it: ``1e7``, ``0.001``, ``4194304`` (integers exactly)."""
    short = re.sub(r"e\+?(-?)0*(\d)", r"e\1\2", f"{v:g}")
    return str(int(v)) if float(short) != v and float(v).is_integer() else short


def _positive(hi: float) -> Range:
    return Range(lo=0.0, hi=hi, lo_open=True)


#: Every parameter's accepted range: one line per parameter (docs/model.md section 10 lists
#: the same ranges; tests/test_hardening.py checks that they agree). The ends keep every
#: cost finite and non-zero rates representable in float64 (no underflow to a zero rate or
#: a zero drawn task) and every array within memory; pairs must also satisfy
#: ``_ORDERED`` and ``N_o_max <= G^2``.
RANGES: dict[str, Range] = {
    "S": Range(lo=1.0, hi=1e7),
    "G": Range(lo=1, hi=MAX_G, integer=True),
    "h": Range(lo=1e-3, hi=1e5),
    "K": Range(lo=0, hi=MAX_K, integer=True),
    "N_c": _positive(1e6),
    "B": Range(lo=1.0, hi=1e12),
    "N0_dBm_Hz": Range(lo=-250.0, hi=0.0),
    "beta0": Range(lo=1e-20, hi=1.0),
    "R_comm": _positive(1e9),
    "link_model": Range(choices=tuple(LINK_MODELS)),
    "nlos_loss_dB": Range(lo=0.0, hi=300.0),
    "p_md_min": Range(lo=1e-6, hi=1e4),
    "p_md_max": Range(lo=1e-6, hi=1e4),
    "p_uav_min": Range(lo=1e-6, hi=1e4),
    "p_uav_max": Range(lo=1e-6, hi=1e4),
    "f_md_min": Range(lo=1e3, hi=1e13),
    "f_md_max": Range(lo=1e3, hi=1e13),
    "f_uav_min": Range(lo=1e3, hi=1e13),
    "f_uav_max": Range(lo=1e3, hi=1e13),
    "F_U": Range(lo=1e3, hi=1e14),
    "f_dc": Range(lo=1e3, hi=1e14),
    "kappa_md": _positive(1e-15),
    "kappa_uav": _positive(1e-15),
    "R_b": Range(lo=1.0, hi=1e12),
    "P_b": _positive(1e4),
    "C_min": Range(lo=1e-6, hi=1e6),
    "C_max": Range(lo=1e-6, hi=1e6),
    "lam": Range(lo=0.0, hi=1e3),
    "s_mean": Range(lo=1.0, hi=1e12),
    "o_mean": Range(lo=1.0, hi=1e12),
    "cycles_per_bit": Range(lo=1e-3, hi=1e6),
    "N_o_min": Range(lo=0, hi=MAX_G**2, integer=True),
    "N_o_max": Range(lo=0, hi=MAX_G**2, integer=True),
    "eps_min": Range(lo=0.0, hi=1e6),
    "eps_max": Range(lo=0.0, hi=1e6),
    "v_max": Range(lo=1e-3, hi=1e4),
    "L": Range(lo=1e-3, hi=1e4),
    "M": Range(lo=0.0, hi=1e6),
    "phi": Range(lo=0.0, hi=100.0),
    "eps": Range(lo=0.0, hi=1e6),
    "flight_model": Range(choices=FLIGHT_MODELS),
    "P0": Range(lo=0.0, hi=1e6),
    "P_i": Range(lo=0.0, hi=1e6),
    "U_tip": _positive(1e4),
    "v0_hover": _positive(1e3),
    "d0": Range(lo=0.0, hi=1e3),
    "rho_air": Range(lo=0.0, hi=1e3),
    "rotor_solidity": Range(lo=0.0, hi=1e3),
    "rotor_area": Range(lo=0.0, hi=1e4),
    "md_layout": Range(choices=MD_LAYOUTS),
    "cluster_parents": Range(lo=1, hi=MAX_K, integer=True),
    "cluster_sigma": _positive(1e7),
}
#: A task's input and output bits and work (docs/model.md section 2); the caps keep costs finite.
TASK_RANGES = {"s": _positive(1e15), "o": Range(lo=0.0, hi=1e15), "c": _positive(1e21)}
_ORDERED = [("p_md_min", "p_md_max"), ("p_uav_min", "p_uav_max"), ("f_md_min", "f_md_max"),
            ("f_uav_min", "f_uav_max"), ("C_min", "C_max"), ("N_o_min", "N_o_max"), ("eps_min", "eps_max")]


def preset_params(preset: str, overrides: dict | None = None) -> Params:
    """The parameters of a preset, with ``overrides`` (name -> value) applied and checked.

    Errors name the preset or ``params.<name>``; the CLI adds its option names.
    """
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r} (expected one of {', '.join(PRESETS)})")
    values = {f.name: getattr(PRESETS[preset], f.name) for f in fields(Params)}
    for key, value in (overrides or {}).items():
        if key not in values:
            raise InputError(f"params.{key}: unknown parameter")
        values[key] = value
    return _params_from_dict(values, "params")


def fixed_eps(overrides: dict | None, eps: float | None = None, option: str = "--eps") -> float | None:
    """The weight the user fixed: ``eps`` (``--eps``) or ``overrides["eps"]`` (``--set eps=``),
    range-checked; None when neither is given (the weight is then drawn). Both given and
    different is an InputError."""
    chosen = [RANGES["eps"].check(v, where) for v, where in ((eps, option), ((overrides or {}).get("eps"), "--set eps"))
              if v is not None]
    if len(chosen) == 2 and chosen[0] != chosen[1]:
        raise InputError(f"{option}: {chosen[0]} contradicts --set eps={chosen[1]}; give one")
    return chosen[0] if chosen else None


def generate(params: Params, seed: int | None, *, preset: str = "custom", grid: Grid | None = None, eps: float | None = None) -> Scenario:
    """Draw a scenario (docs/model.md sections 1-2) from ``default_rng(seed)``; see the module doc.

    ``grid``: use this obstacle grid (a Moving AI map, ``params.G`` must equal its side)
    instead of drawing obstacles. ``eps``: fix the weight instead of using the draw.
    """
    if params.K * params.lam > MAX_TASKS:
        raise InputError(f"params.K, params.lam: K lam = {params.K * params.lam:g} expected tasks exceed the maximum {MAX_TASKS}")
    rng, _ = make_rng(seed)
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


#: Plain redraws of a clustered MD before ``_draw_near`` samples the square exactly, and
#: the chance of the square under the MD's normal below which it does so at once.
NEAR_TRIES = 100
MIN_IN_SQUARE = 1e-3
#: Truncated draws per call (the first free one is kept).
NEAR_BATCH = 64


def _draw_near(rng: np.random.Generator, grid: Grid, centre: np.ndarray, sigma: float, side: float,
               max_tries: int = 100_000) -> np.ndarray:
    """``centre + N(0, sigma^2 I)`` redrawn until inside ``[0, side)^2`` and in a free cell.

    After ``NEAR_TRIES`` plain draws, or at once when the square has a chance below
    ``MIN_IN_SQUARE`` (a ``sigma`` far above ``side``), each coordinate is drawn from the normal truncated to ``[0, side)`` (the same
    conditional distribution, with no rejection for the square), then redrawn only on the
    free-cell test. InputError when even that finds no free cell (a ``sigma`` far below a
    cell around a parent inside an obstacle): no free point has a representable chance."""
    from scipy.special import ndtr

    a, b = (0.0 - centre) / sigma, (side - centre) / sigma
    in_square = float(np.prod(ndtr(b) - ndtr(a)))
    for _ in range(NEAR_TRIES if in_square >= MIN_IN_SQUARE else 0):
        point = centre + rng.normal(0.0, sigma, size=2)
        if np.all((point >= 0.0) & (point < side)) and grid.is_free(grid.cell_of(point)):
            return point
    below = np.nextafter(side, 0.0)
    for _ in range(max_tries // NEAR_BATCH):
        points = np.minimum(centre + sigma * _truncated_normal(rng, a, b, (NEAR_BATCH, 2)), below)
        free = grid.is_free(grid.cell_of(points))
        if np.any(free):
            return points[int(np.argmax(free))]
    raise InputError(f"params.cluster_sigma: {sigma:g} leaves no free cell a representable chance near parent "
                     f"{centre.tolist()} (it lies in an obstacle); use a larger cluster_sigma or another seed")


def _truncated_normal(rng: np.random.Generator, a, b, size) -> np.ndarray:
    """Standard normal draws truncated to ``[a, b]`` per coordinate, by the inverse CDF
    (mirrored so the interval sits on the precise left side of ``ndtr``); an interval so
    deep in the tail that its CDF underflows gives its end nearest to 0."""
    from scipy.special import ndtr, ndtri

    flip = np.asarray(a) > 0
    lo, hi = np.where(flip, -np.asarray(b), a), np.where(flip, -np.asarray(a), b)
    top = ndtr(hi)
    u = rng.uniform(ndtr(lo), top, size)
    with np.errstate(divide="ignore"):
        z = np.where(top > 0, np.clip(ndtri(u), lo, hi), hi)
    return np.where(flip, -z, z)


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
    """Write ``scenario`` to ``path``, after checking that ``load`` would accept it (a map
    scenario whose preset needs more cells than the map has, say): what a later command
    would refuse is refused here, InputError naming the file and the field."""
    try:
        from_json_dict(json.loads(dumps(scenario)))
    except InputError as exc:
        raise InputError(f"{path}: refusing to write a scenario that would not load back: {exc}") from None
    try:
        Path(path).write_text(dumps(scenario))
    except OSError as exc:
        raise InputError(f"{path}: cannot write scenario: {exc.strerror}") from None


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file; every problem is an ``InputError`` naming the field."""
    obj = load_json(path, "scenario")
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
    return RANGES[key].check(value, where)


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
        rows.append((task["md"], *(TASK_RANGES[key].check(task[key], f"{where}.{key}") for key in ("s", "o", "c"))))
    arr = np.array(rows, dtype=float).reshape(-1, 4)
    return arr[:, 0].astype(np.int64), arr[:, 1], arr[:, 2], arr[:, 3]
