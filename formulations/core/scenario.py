"""Scenarios: presets, seeded generation (docs/model.md sections 1-2, 9) and the
``uavfog-scenario/1`` JSON format with full validation (docs/interface.md).

Generation draws, from one ``numpy.random.default_rng(seed)`` and in this order:
the obstacle count ``N_o ~ UniformInt[N_o_min, N_o_max]`` and that many distinct cells
(skipped for a Moving AI map); the UAV start, uniform in ``[0, S/2]^2`` until its cell is
free; the MD positions (below); the task counts ``N_j ~ Poisson(lam)``; inputs
``s ~ Exp(s_mean)``; outputs ``o ~ Exp(o_mean)``; and the weight ``eps ~ U[eps_min, eps_max]``
(drawn even when ``eps`` is given, so fixing the weight never changes the world). Work is
``c = cycles_per_bit * s``. A fleet's further starts (``n_uav > 1``) come from a stream of
their own (``fleet_starts``, docs/model.md section 12), so they change nothing above.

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
``epoch_s`` (a stream's epoch, docs/model.md section 11) is written only when it is set
(``OMITTED_AT_DEFAULT``), so every file that does not set it keeps its bytes.
``n_uav`` and ``uav_starts`` are written only for a fleet (``n_uav > 1``), so a one-UAV
file is what it was before fleets existed (``OMITTED_AT_DEFAULT``).
The weight is fixed by ``generate(..., eps=X)``; ``fixed_eps`` merges the two ways a user
fixes it (``--eps X`` and ``--set eps=X``).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, fields
from itertools import chain
from operator import itemgetter
from pathlib import Path

import numpy as np

from formulations.core.errors import InputError
from formulations.core.jsonfile import load_json
from formulations.core.grid import Grid, grid_from_cells, load_movingai
from formulations.core.links import BUILTIN as BUILTIN_LINK_MODELS
from formulations.core.links import names as link_model_names
from formulations.core.model import FLIGHT_MODELS, MD_LAYOUTS, Params, Scenario, is_number
from formulations.core.ranges import Range, is_int
from formulations.core.result import make_rng

FORMAT = "uavfog-scenario/1"
#: Largest grid side G (a 2048^2 grid already takes ~0.3 GB in the planners' move tables).
MAX_G = 2048
#: Largest MD count K.
MAX_K = 100_000
#: Largest expected task count ``K lam`` of a generated batch.
MAX_TASKS = 1_000_000
#: Largest fleet (``n_uav``, docs/model.md section 12).
MAX_UAV = 16
#: The spawn key of the fleet's starts: ``SeedSequence(seed, spawn_key=(FLEET_STREAM,))``,
#: a stream of its own (docs/model.md section 12), the bytes of ``fleet`` as an integer.
FLEET_STREAM = int.from_bytes(b"fleet", "big")

#: The presets (docs/model.md section 10): ``paper`` is the ``Params`` defaults.
PRESETS: dict[str, Params] = {
    "paper": Params(),
    "small": Params(S=2000.0, K=3, lam=1.0, G=20, N_o_min=60, N_o_max=60),
}

def _positive(hi: float) -> Range:
    return Range(lo=0.0, hi=hi, lo_open=True)


@dataclass(frozen=True)
class Param:
    """One row of the parameter table (docs/model.md section 10): the name, its accepted
    range, unit, symbol and meaning; ``note`` a rule beyond the range; ``optional``: a
    scenario file may lack it (it came after the first ``uavfog-scenario/1`` files, which
    load with its default); ``shown``: the ``paper`` column when it is not the default;
    ``omitted_at_default``: a scenario file leaves the parameter out while it holds its
    default (so the files of every scenario that does not set it keep their bytes:
    ``epoch_s``, ``n_uav``). The default itself is the ``Params`` field's (one place;
    ``tests/test_param_table.py`` checks that the rows are ``Params``'s fields, in order)."""

    name: str
    range: Range
    unit: str = "-"
    symbol: str = ""
    doc: str = ""
    note: str = ""
    optional: bool = False
    shown: str = ""
    omitted_at_default: bool = False


_ROTARY = "rotary flight (section 7)"

#: The parameter table, in ``Params`` order: the one source of ``RANGES``,
#: ``OPTIONAL_PARAMS`` and docs/model.md section 10 (``scripts/param_table.py`` writes it).
#: The ranges' ends keep every cost finite and non-zero rates representable in float64 (no
#: underflow to a zero rate or a zero drawn task) and every array within memory; pairs must
#: also satisfy ``ORDERED_PAIRS`` and ``N_o_max <= G^2``.
PARAMETERS: tuple[Param, ...] = (
    Param("S", Range(lo=1.0, hi=1e7), "m", "S", "side of the square area"),
    Param("G", Range(lo=1, hi=MAX_G, integer=True), "cells per side", "G", "grid side; cell side a = S / G"),
    Param("h", Range(lo=1e-3, hi=1e5), "m", "h", "UAV altitude"),
    Param("K", Range(lo=0, hi=MAX_K, integer=True), "MDs", "K", "mobile devices", note="K lam <= 1e6 when generated"),
    Param("n_uav", Range(lo=1, hi=MAX_UAV, integer=True), "UAVs", "U", "UAVs of the fleet (section 12)", optional=True,
          omitted_at_default=True),
    Param("N_c", _positive(1e6), "channels", "N_c", "channels shared by the offloaded tasks"),
    Param("B", Range(lo=1.0, hi=1e12), "Hz", "B", "bandwidth of one channel"),
    Param("N0_dBm_Hz", Range(lo=-250.0, hi=0.0), "dBm/Hz", "N0", "noise density"),
    Param("beta0", Range(lo=1e-20, hi=1.0), "- (gain at 1 m)", "beta0", "channel gain at the reference distance"),
    Param("R_comm", _positive(1e9), "m", "R_comm", "offloading range (horizontal)"),
    Param("link_model", Range(choices=BUILTIN_LINK_MODELS, registered=link_model_names), "", "",
          "link model (section 3)"),
    Param("nlos_loss_dB", Range(lo=0.0, hi=300.0), "dB", "", "gain lost by a blocked link under `nlos`"),
    Param("p_md_min", Range(lo=1e-6, hi=1e4), "W", "p_j min", "MD transmit power, lower bound"),
    Param("p_md_max", Range(lo=1e-6, hi=1e4), "W", "p_j max", "MD transmit power, upper bound"),
    Param("p_uav_min", Range(lo=1e-6, hi=1e4), "W", "p^U min", "UAV transmit power, lower bound"),
    Param("p_uav_max", Range(lo=1e-6, hi=1e4), "W", "p^U max", "UAV transmit power, upper bound"),
    Param("f_md_min", Range(lo=1e3, hi=1e13), "Hz", "f_j min", "MD CPU frequency, lower bound"),
    Param("f_md_max", Range(lo=1e3, hi=1e13), "Hz", "f_j max", "MD CPU frequency, upper bound"),
    Param("f_uav_min", Range(lo=1e3, hi=1e13), "Hz", "f^U min", "UAV CPU frequency per task, lower bound"),
    Param("f_uav_max", Range(lo=1e3, hi=1e13), "Hz", "f^U max", "UAV CPU frequency per task, upper bound"),
    Param("F_U", Range(lo=1e3, hi=1e14), "Hz", "F_U", "UAV CPU budget"),
    Param("f_dc", Range(lo=1e3, hi=1e14), "Hz", "f_DC", "data-centre CPU frequency"),
    Param("kappa_md", _positive(1e-15), "J/(cycle Hz^2)", "kappa_M", "MD energy coefficient"),
    Param("kappa_uav", _positive(1e-15), "J/(cycle Hz^2)", "kappa_U", "UAV energy coefficient"),
    Param("R_b", Range(lo=1.0, hi=1e12), "bit/s", "R_b", "backhaul rate UAV <-> DC, each way"),
    Param("P_b", _positive(1e4), "W", "P_b", "UAV transmit power on the backhaul"),
    Param("C_min", Range(lo=1e-6, hi=1e6), "channels", "", "channels of one offloaded task, lower bound"),
    Param("C_max", Range(lo=1e-6, hi=1e6), "channels", "", "channels of one offloaded task, upper bound"),
    Param("lam", Range(lo=0.0, hi=1e3), "tasks per MD", "lambda", "mean of the Poisson task count"),
    Param("s_mean", Range(lo=1.0, hi=1e12), "bit", "E[s]", "mean input size"),
    Param("o_mean", Range(lo=1.0, hi=1e12), "bit", "E[o]", "mean output size"),
    Param("cycles_per_bit", Range(lo=1e-3, hi=1e6), "cycle/bit", "c/s", "work per input bit"),
    Param("N_o_min", Range(lo=0, hi=MAX_G**2, integer=True), "cells", "N_o min", "obstacle count, lower end"),
    Param("N_o_max", Range(lo=0, hi=MAX_G**2, integer=True), "cells", "N_o max", "obstacle count, upper end",
          note="<= G^2"),
    Param("md_layout", Range(choices=MD_LAYOUTS), "", "", "MD placement (section 1)", optional=True),
    Param("cluster_parents", Range(lo=1, hi=MAX_K, integer=True), "parents", "", "cluster centres of `clustered`",
          optional=True),
    Param("cluster_sigma", _positive(1e7), "m", "sigma", "cluster spread of `clustered`", optional=True),
    Param("eps_min", Range(lo=0.0, hi=1e6), "s/J", "eps min", "weight of energy, lower end of its draw"),
    Param("eps_max", Range(lo=0.0, hi=1e6), "s/J", "eps max", "weight of energy, upper end of its draw"),
    Param("v_max", Range(lo=1e-3, hi=1e4), "m/s", "v_max", "UAV speed"),
    Param("L", Range(lo=1e-3, hi=1e4), "s", "L", "slot length"),
    Param("M", Range(lo=0.0, hi=1e6), "kg", "M", "effective mass (break-even calibration, section 7)"),
    Param("flight_model", Range(choices=FLIGHT_MODELS), "", "", "flight energy model (section 7)", optional=True),
    Param("P0", Range(lo=0.0, hi=1e6), "W", "P0", f"blade profile power, {_ROTARY}", optional=True),
    Param("P_i", Range(lo=0.0, hi=1e6), "W", "P_i", f"induced power in hover, {_ROTARY}", optional=True),
    Param("U_tip", _positive(1e4), "m/s", "U_tip", f"rotor tip speed, {_ROTARY}", optional=True),
    Param("v0_hover", _positive(1e3), "m/s", "v0", f"mean induced velocity in hover, {_ROTARY}", optional=True),
    Param("d0", Range(lo=0.0, hi=1e3), "-", "d0", f"fuselage drag ratio, {_ROTARY}", optional=True),
    Param("rho_air", Range(lo=0.0, hi=1e3), "kg/m^3", "rho", f"air density, {_ROTARY}", optional=True),
    Param("rotor_solidity", Range(lo=0.0, hi=1e3), "-", "s", f"rotor solidity, {_ROTARY}", optional=True),
    Param("rotor_area", Range(lo=0.0, hi=1e4), "m^2", "A", f"rotor disc area, {_ROTARY}", optional=True),
    Param("epoch_s", Range(lo=0.0, hi=1e6, lo_open=True, null="one diagonal move at v_max, in whole slots"), "s", "",
          "length of an epoch of a stream (section 11)", optional=True, omitted_at_default=True,
          shown="null (one diagonal move: 14.2)"),
    Param("phi", Range(lo=0.0, hi=100.0), "-", "phi", "turn cost of the trajectory value (section 6)"),
    Param("eps", Range(lo=0.0, hi=1e6), "s/J", "eps", "weight of energy of this scenario",
          shown="drawn from [eps_min, eps_max]"),
)

#: Every parameter's accepted range (from ``PARAMETERS``).
RANGES: dict[str, Range] = {p.name: p.range for p in PARAMETERS}
#: Parameters a scenario file may lack; a missing one takes the ``Params`` default (module doc).
OPTIONAL_PARAMS = frozenset(p.name for p in PARAMETERS if p.optional)
#: Parameters a scenario file leaves out while they hold their ``Params`` default.
OMITTED_AT_DEFAULT = frozenset(p.name for p in PARAMETERS if p.omitted_at_default)
#: A task's input and output bits and work (docs/model.md section 2); the caps keep costs finite.
TASK_RANGES = {"s": _positive(1e15), "o": Range(lo=0.0, hi=1e15), "c": _positive(1e21)}
#: Pairs (lower, upper) of parameters that must be ordered, lower <= upper.
ORDERED_PAIRS = [("p_md_min", "p_md_max"), ("p_uav_min", "p_uav_max"), ("f_md_min", "f_md_max"),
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
    task_md, s, o, c = draw_tasks(rng, params)
    drawn_eps = float(rng.uniform(params.eps_min, params.eps_max))
    params = params.with_(eps=drawn_eps if eps is None else float(eps))
    return Scenario(params=params, grid=grid, mds=mds, uav_start=uav_start, task_md=task_md,
                    s=s, o=o, c=c, preset=preset, seed=seed,
                    uav_starts=fleet_starts(uav_start, grid, params, seed))


def draw_tasks(rng: np.random.Generator, params: Params):
    """One batch (docs/model.md section 2), in the draw order of the module doc: the task
    counts ``N_j ~ Poisson(lam)``, then every input ``s``, then every output ``o``; the
    columns ``task_md, s, o, c`` in batch order, ``c = cycles_per_bit * s``."""
    counts = rng.poisson(params.lam, size=params.K)
    task_md = np.repeat(np.arange(params.K), counts)
    s = rng.exponential(params.s_mean, size=len(task_md))
    o = rng.exponential(params.o_mean, size=len(task_md))
    return task_md, s, o, params.cycles_per_bit * s


def fleet_starts(first: np.ndarray, grid: Grid, params: Params, seed: int | None) -> np.ndarray:
    """The fleet's starts (``n_uav``, 2): ``first`` (the scenario's ``uav_start``), then each
    further UAV uniform in ``[0, S/2]^2`` until its cell is free, from the fleet's own stream
    ``SeedSequence(seed, spawn_key=(FLEET_STREAM,))`` (docs/model.md section 12): the
    scenario's stream is not touched, and the starts of U UAVs are the first U of U + 1's."""
    if params.n_uav == 1:
        return first[None, :]
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(FLEET_STREAM,)))
    return np.array([first] + [_draw_free_point(rng, grid, params.S / 2) for _ in range(params.n_uav - 1)])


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
        "params": written_params(scenario.params),
        "obstacles": obstacles.tolist(),
        "mds": scenario.mds.tolist(),
        "uav_start": scenario.uav_start.tolist(),
        **({"uav_starts": scenario.uav_starts.tolist()} if scenario.n_uav > 1 else {}),
        "tasks": [{"md": int(j), "s": float(s), "o": float(o), "c": float(c)}
                  for j, s, o, c in zip(scenario.task_md, scenario.s, scenario.o, scenario.c)],
    }


def written_params(params: Params) -> dict:
    """The ``params`` object of a scenario file: every parameter, except those of
    ``OMITTED_AT_DEFAULT`` while they hold their default."""
    return {f.name: getattr(params, f.name) for f in fields(Params)
            if f.name not in OMITTED_AT_DEFAULT or getattr(params, f.name) != f.default}


def dumps(scenario: Scenario) -> str:
    """Deterministic text: one top-level key per line, compact values (same scenario, same bytes)."""
    obj = to_json_dict(scenario)
    body = ",\n".join(f" {json.dumps(k)}: {json.dumps(v, separators=(',', ':'), allow_nan=False)}" for k, v in obj.items())
    return "{\n" + body + "\n}\n"


def content_hash(scenario: Scenario) -> str:
    """SHA-256 (hex) of the scenario file's bytes (``dumps``): equal hashes, equal scenarios.
    What the results store, the environments' caches and ``compare.testing`` key on."""
    return hashlib.sha256(dumps(scenario).encode()).hexdigest()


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


def load(path: str | Path, *, time_limit: float | None = None) -> Scenario:
    """Read and validate a scenario file; every problem is an ``InputError`` naming the field.
    ``time_limit`` (seconds): ``deadline.OutOfTime`` (an InputError) naming the file when
    reading it takes longer (``jsonfile.load_json``)."""
    obj = load_json(path, "scenario", time_limit=time_limit)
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
    if seed is not None and not is_int(seed):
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
    starts = _fleet_starts(obj, start, grid, params)
    task_md, s, o, c = _tasks(obj["tasks"], params.K)
    return Scenario(params=params, grid=grid, mds=mds, uav_start=start, task_md=task_md, s=s, o=o, c=c,
                    preset=obj["preset"], seed=seed, uav_starts=starts)


def _fleet_starts(obj: dict, start: np.ndarray, grid: Grid, params: Params) -> np.ndarray:
    """``uav_starts``: ``params.n_uav`` free points of the area, the first ``uav_start``;
    required when ``n_uav > 1``, optional (then ``[uav_start]``) when it is 1."""
    U = params.n_uav
    if "uav_starts" not in obj:
        if U > 1:
            raise InputError(f"uav_starts: missing field (params.n_uav = {U} needs {U} starts)")
        return start[None, :]
    starts = _points(obj["uav_starts"], "uav_starts", params.S)
    if len(starts) != U:
        raise InputError(f"uav_starts: {len(starts)} starts listed but params.n_uav = {U}")
    if not np.array_equal(starts[0], start):
        raise InputError(f"uav_starts[0]: {starts[0].tolist()} must equal uav_start {start.tolist()}")
    _require_free(grid, starts, "uav_starts")
    return starts


def _params_from_dict(values: dict, where: str, *, require_all: bool = False) -> Params:
    names = Params.names()
    for key in values:
        if key not in names:
            raise InputError(f"{where}.{key}: unknown parameter")
    if require_all:
        for key in names:
            if key not in values and key not in OPTIONAL_PARAMS | OMITTED_AT_DEFAULT:
                raise InputError(f"{where}.{key}: missing parameter")
    checked = {key: _check_param(key, values[key], f"{where}.{key}") for key in values}
    for lo, hi in ORDERED_PAIRS:
        if lo in checked and hi in checked and checked[lo] > checked[hi]:
            raise InputError(f"{where}.{lo}: {checked[lo]} exceeds {hi} = {checked[hi]}")
    params = Params(**checked)
    if params.N_o_max > params.G**2:
        raise InputError(f"{where}.N_o_max: {params.N_o_max} obstacles do not fit in a {params.G}x{params.G} grid")
    return params


def _check_param(key: str, value, where: str):
    return RANGES[key].check(value, where)


def _obstacle_cells(value, G: int) -> np.ndarray:
    if not isinstance(value, list):
        raise InputError("obstacles: must be a list of [col, row] pairs")
    cells = _json_rows(value, 2, _INTEGERS, np.int64)
    if cells is None or not np.all((cells >= 0) & (cells < G)):
        cells = np.array([_obstacle_cell(cell, f"obstacles[{k}]", G) for k, cell in enumerate(value)],
                         dtype=np.int64).reshape(-1, 2)
    if len(np.unique(cells, axis=0)) != len(cells):
        raise InputError("obstacles: a cell is listed twice")
    return cells


def _obstacle_cell(cell, where: str, G: int) -> list:
    if not (isinstance(cell, list) and len(cell) == 2 and all(is_int(v) for v in cell)):
        raise InputError(f"{where}: must be a pair of integers [col, row]")
    if not all(0 <= v < G for v in cell):
        raise InputError(f"{where}: cell {cell} outside the {G}x{G} grid")
    return cell


#: The exact types ``json.loads`` gives a JSON integer and a JSON number (a bool is neither).
_INTEGERS = frozenset({int})
_NUMBERS = frozenset({int, float})


def _json_rows(value: list, width: int, kinds: frozenset, dtype) -> np.ndarray | None:
    """``value`` as an (n, width) array of ``dtype`` when it is a list of lists of ``width``
    entries whose types are exactly ``kinds`` (what the JSON parser gives), checked in bulk;
    None otherwise, and the caller checks entry by entry, for the message naming the first
    bad one (the only path for other Python types, e.g. numpy scalars)."""
    if set(map(type, value)) - {list} or set(map(len, value)) - {width}:
        return None
    flat = list(chain.from_iterable(value))
    if set(map(type, flat)) - kinds:
        return None
    try:
        return np.array(flat, dtype=dtype).reshape(-1, width)
    except OverflowError:  # an integer beyond int64: the entry-by-entry check names it
        return None


def _point(value, where: str, S: float) -> np.ndarray:
    if not (isinstance(value, list) and len(value) == 2 and all(is_number(v) for v in value)):
        raise InputError(f"{where}: must be a pair of numbers [x, y] in metres")
    if not all(math.isfinite(v) and 0 <= v < S for v in value):
        raise InputError(f"{where}: point {value} outside the area [0, {S:g})^2")
    return np.array(value, dtype=float)


def _points(value, where: str, S: float) -> np.ndarray:
    if not isinstance(value, list):
        raise InputError(f"{where}: must be a list of [x, y] points")
    points = _json_rows(value, 2, _NUMBERS, float)
    if points is None or not np.all(np.isfinite(points) & (points >= 0) & (points < S)):
        points = np.array([_point(v, f"{where}[{k}]", S) for k, v in enumerate(value)], dtype=float)
    return points.reshape(-1, 2)


def _require_free(grid: Grid, points: np.ndarray, where: str) -> None:
    free = grid.is_free(grid.cell_of(points))
    if not np.all(free):
        k = int(np.flatnonzero(~free)[0])
        label = where if where == "uav_start" else f"{where}[{k}]"
        raise InputError(f"{label}: point {points[k].tolist()} lies in an obstacle cell")


#: The fields of a task object, in the order of the checks and of ``_tasks``'s columns.
TASK_FIELDS = ("md", "s", "o", "c")


def _tasks(value, K: int):
    """The task list as columns ``task_md, s, o, c``: checked in bulk when every task is a
    plain JSON object (``_task_columns``), else task by task (``_task_row``), which names
    the first bad one; both accept and reject the same lists."""
    if not isinstance(value, list):
        raise InputError("tasks: must be a list of task objects")
    columns = _task_columns(value, K)
    if columns is None:
        rows = np.array([_task_row(task, f"tasks[{k}]", K) for k, task in enumerate(value)], dtype=float).reshape(-1, 4)
        columns = (rows[:, 0].astype(np.int64), rows[:, 1], rows[:, 2], rows[:, 3])
    return columns


def _task_columns(value: list, K: int):
    """``_tasks``'s columns when every task is an object with the four fields of exact JSON
    types, every MD index exists and every number lies in ``TASK_RANGES``; None otherwise."""
    if set(map(type, value)) - {dict}:
        return None
    try:
        columns = tuple(zip(*map(itemgetter(*TASK_FIELDS), value))) or ((),) * 4
    except KeyError:
        return None
    if set(map(type, columns[0])) - _INTEGERS or set(map(type, chain(*columns[1:]))) - _NUMBERS:
        return None
    try:
        md = np.array(columns[0], dtype=np.int64)
    except OverflowError:
        return None
    numbers = [np.array(col, dtype=float) for col in columns[1:]]
    if not np.all((md >= 0) & (md < K)):
        return None
    if not all(np.all(np.isfinite(v) & TASK_RANGES[key].within(v)) for key, v in zip(TASK_FIELDS[1:], numbers)):
        return None
    return (md, *numbers)


def _task_row(task, where: str, K: int) -> tuple:
    if not isinstance(task, dict):
        raise InputError(f"{where}: must be an object with md, s, o, c")
    for key in TASK_FIELDS:
        if key not in task:
            raise InputError(f"{where}.{key}: missing field")
    if not is_int(task["md"]):
        raise InputError(f"{where}.md: must be an integer MD index")
    if not 0 <= task["md"] < K:
        raise InputError(f"{where}.md: MD {task['md']} does not exist (K = {K})")
    return (task["md"], *(TASK_RANGES[key].check(task[key], f"{where}.{key}") for key in TASK_FIELDS[1:]))
