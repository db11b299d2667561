"""``uavfog plan``: one trajectory planner on a scenario or a Moving AI map (docs/interface.md).

For a map, ``--from/--to`` are cells ``x,y`` and are required; for a scenario they are
metres and default to the UAV start and the target MD (docs/model.md section 7). Points of the
returned path are in the grid's unit: cells for maps, metres for scenarios. ``--octile``
(exact planner only) minimizes pure octile length. ``--time-limit`` and
``--ompl-planner`` apply to the OMPL planner, which by default stops on its iteration budget
(reproducible); ``--time-limit`` adds a wall-clock limit for the whole call (not
reproducible when it binds: status "time_limit"). An OMPL run without an exact solution
returns an empty path (status "time_limit" or "iteration_limit").
"""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

import numpy as np

from compare.commands.common import add_seed, option
from formulations.core.errors import InputError
from formulations.core.grid import Grid, load_movingai
from formulations import registry
from formulations.paths.graph import validate_endpoints

OMPL_PLANNERS = ("rrtstar", "bitstar", "informedrrtstar")


def register(sub) -> None:
    from compare.cli import add_json_flag

    p = sub.add_parser("plan", help="plan the UAV trajectory on a scenario or a Moving AI map")
    p.add_argument("input", help="scenario file (JSON) or Moving AI map (.map)")
    p.add_argument("--planner", required=True, help=" | ".join(registry.names("planner")))
    p.add_argument("--from", dest="from_", default=None, metavar="X,Y", help="start: cell (map) or metres (scenario)")
    p.add_argument("--to", default=None, metavar="X,Y", help="goal: cell (map) or metres (scenario)")
    p.add_argument("--octile", action="store_true", help="exact planner: pure 8-connected length, no turn cost")
    p.add_argument("--time-limit", type=float, default=None, metavar="S", help="OMPL wall-clock limit for the whole call (default: none, the reproducible iteration budget)")
    p.add_argument("--ompl-planner", default="bitstar", choices=OMPL_PLANNERS)
    add_seed(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> dict:
    if args.octile and args.planner != "exact":
        raise InputError("--octile: only the exact planner has an octile mode")
    if args.time_limit is not None and not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise InputError(f"--time-limit: must be a finite number > 0, got {args.time_limit}")
    if (args.from_ is None) != (args.to is None):
        raise InputError("--from/--to: give both or neither")
    grid, start, goal, phi = _problem(args)
    try:
        validate_endpoints(grid, start, goal)
    except InputError as exc:
        raise InputError(f"{args.input}: --from/--to: {exc}") from None
    with option("--planner"):
        spec = registry.get("planner", args.planner)
    result = spec.entry(grid, start, goal, settings=_settings(spec, args, phi), rng=args.seed)
    return result.to_json()


def _problem(args) -> tuple[Grid, tuple[int, int], tuple[int, int], float]:
    """Grid, start cell, goal cell and phi from a map or a scenario file."""
    if Path(args.input).suffix == ".map":
        grid = load_movingai(args.input)
        if args.from_ is None:
            raise InputError(f"{args.input}: --from/--to: a map needs start and goal cells")
        return grid, _cell(args.from_, "--from"), _cell(args.to, "--to"), 2.0
    from formulations.core import scenario as scenario_io

    scen = scenario_io.load(args.input)
    grid = scen.grid
    if args.from_ is None:
        points = scen.uav_start, scen.mds[scenario_io.target_md(scen)]
    else:
        points = _in_area(_numbers(args.from_, "--from"), "--from", scen), _in_area(_numbers(args.to, "--to"), "--to", scen)
    start, goal = (tuple(int(v) for v in grid.cell_of(p)) for p in points)
    return grid, start, goal, scen.params.phi


def _settings(spec, args, phi: float):
    """The planner's settings: its defaults with the scenario's ``phi``, and the options of
    this command that its settings have (``--octile``, ``--ompl-planner``, ``--time-limit``)."""
    cls = spec.settings_class()
    if cls is None:
        return None
    names = {f.name for f in fields(cls)}
    values = {"phi": phi, "octile": args.octile, "planner": args.ompl_planner}
    values = {k: v for k, v in values.items() if k in names}
    with option("--time-limit"):
        return spec.make_settings(values, time_limit=args.time_limit)


def _numbers(text: str, option: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (2,) or not np.all(np.isfinite(values)):
        raise InputError(f"{option}: expected two numbers 'x,y', got {text!r}")
    return values


def _in_area(point: np.ndarray, option: str, scen) -> np.ndarray:
    """A scenario point must lie in ``[0, S)^2`` (docs/interface.md section 1)."""
    S = scen.params.S
    if not np.all((point >= 0) & (point < S)):
        raise InputError(f"{option}: point {point.tolist()} outside the area [0, {S:g})^2")
    return point


def _cell(text: str, option: str) -> tuple[int, int]:
    values = _numbers(text, option)
    if not np.all(values == np.round(values)):
        raise InputError(f"{option}: a map cell needs two integers 'x,y', got {text!r}")
    if not np.all(np.abs(values) < 2**31):
        raise InputError(f"{option}: cell {text} outside any map")
    return int(values[0]), int(values[1])
