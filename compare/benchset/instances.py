"""The instances of ``uavfog-bench/1``: families, recipes, and the scenario a recipe rebuilds.

An instance is ``(id, family, kind, recipe)``; ``kind`` says what an answer is:

- ``assignment``: a decision at one UAV position. Recipe ``{"preset", "seed",
  "overrides", "at"}``: the scenario is ``uavfog scenario --preset P --seed S --set k=v``
  (``generate(preset_params(P, overrides), S)``, the weight fixed when ``eps`` is among the
  overrides, docs/interface.md "Scenarios") and ``at`` the position in metres;
- ``path``: a grid path between two cells of a shipped Moving AI map. Recipe ``{"map",
  "scen_row", "start", "goal", "optimal_length"}`` (a row of the map's ``.map.scen``);
- ``mission``: the global stop point (docs/model.md section 9). Recipe ``{"preset",
  "seed", "overrides"}``;
- ``horizon``: a stream of batches (docs/model.md section 11). Recipe ``{"preset",
  "seed", "overrides", "epochs"}``: the scenario (epoch 0's batch) as for a mission, and
  the stream of its ``epochs`` batches (``formulations.stream.model.Stream``);
- ``fleet-assignment``: a decision of a fleet of ``n_uav`` UAVs (docs/model.md section 12)
  at U positions. Recipe ``{"preset", "seed", "overrides", "at"}`` as an assignment's, with
  ``n_uav`` among the overrides and ``at`` a list of U points (``drawn_fleet_positions``);
- ``fleet-mission``: the certified global placement of a fleet (docs/model.md section 13):
  where each of ``n_uav`` UAVs stops, from the scenario's ``uav_starts``. Recipe
  ``{"preset", "seed", "overrides"}`` as a mission's, with ``n_uav`` among the overrides.

``definitions(version)`` builds a version's instance list from the family tables below:
version 2 is every instance of version 1 and the ``horizon``, fleet and fleet-mission families. The set file
(``compare.benchset.release``) stores the result, so the tables are the build's input only.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from compare.benchset import VERSION_1, VERSION_2
from formulations.core import scenario as scenario_io
from formulations.core.errors import InputError
from formulations.core.grid import Grid, load_movingai, load_movingai_scen
from formulations.core.model import Scenario
from formulations.data import movingai_map, movingai_scen

#: The kinds whose recipe holds the UAV position(s) ``at``.
POSITIONED_KINDS = ("assignment", "fleet-assignment")


@dataclass(frozen=True)
class Instance:
    """One instance of the set; ``recipe`` is a plain JSON object (module doc)."""

    id: str
    family: str
    kind: str
    recipe: dict

    def position(self):
        """The UAV position of an assignment instance (metres, (2,)), the positions of a
        fleet-assignment one ((U, 2)), else None."""
        return np.asarray(self.recipe["at"], dtype=float) if self.kind in POSITIONED_KINDS else None


# ---------------------------------------------------------------------------------------
# Rebuilding an instance
# ---------------------------------------------------------------------------------------


def build_scenario(recipe: dict) -> Scenario:
    """The scenario of an assignment or mission recipe, exactly as ``uavfog scenario`` makes it."""
    overrides = dict(recipe.get("overrides", {}))
    params = scenario_io.preset_params(recipe["preset"], overrides)
    eps = scenario_io.fixed_eps(overrides, option="recipe.overrides.eps")
    return scenario_io.generate(params, int(recipe["seed"]), preset=recipe["preset"], eps=eps)


@lru_cache(maxsize=8)
def map_grid(name: str) -> Grid:
    """The obstacle grid of a shipped Moving AI map (cached: path instances share maps)."""
    return load_movingai(movingai_map(name))


def map_bytes(inst: Instance) -> bytes:
    """The ``.map`` file bytes of a path instance (what its ``sha256`` hashes)."""
    return movingai_map(inst.recipe["map"]).read_bytes()


def generated_bytes(inst: Instance) -> bytes:
    """The ``uavfog-scenario/1`` file bytes of a generated recipe (what its ``sha256`` hashes)."""
    return scenario_io.dumps(build_scenario(inst.recipe)).encode()


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# ---------------------------------------------------------------------------------------
# The families (docs/bench.md lists what each stresses)
# ---------------------------------------------------------------------------------------

#: Seed of the drawn positions: the position of instance seed s is drawn from
#: ``default_rng([POSITION_SEED, s])``; the drawn point is stored in the recipe.
POSITION_SEED = 20261217

#: Assignment families: name -> (seed base, overrides, instances at the start, at drawn points).
ASSIGNMENT_FAMILIES = {
    "paper": (0, {}, 8, 8),
    "clustered": (100, {"md_layout": "clustered"}, 8, 8),
    "blocked": (200, {"link_model": "blocked"}, 6, 6),
    "nlos": (300, {"link_model": "nlos"}, 6, 6),
    "channel-tight": (400, {"N_c": 10, "R_comm": 5000}, 6, 6),
}
#: The ``eps`` family: fixed weights, two instances at the start and one at a drawn point each.
EPS_VALUES = (0.0, 0.1, 1.0, 10.0)
EPS_SEED = 500
#: The ``scale`` family: K MDs with R_comm = 8000, two instances at the start each.
SCALE_K = (200, 500, 1000)
SCALE_SEED = 600
#: Path rows per shipped map, spread over the later (longer) half of its ``.map.scen``.
PATH_ROWS = {"Berlin_0_256": 5, "Boston_0_256": 5, "London_0_256": 5, "Paris_0_256": 5,
             "Berlin_0_512": 3, "Boston_0_1024": 2}
#: Mission families: name -> (seed base, overrides, instances).
MISSION_FAMILIES = {"mission-uniform": (700, {}, 4), "mission-clustered": (800, {"md_layout": "clustered"}, 4)}

#: The ``horizon`` family (version 2): per horizon H and MD layout, instances of seeds
#: ``HORIZON_SEED + 100 * k + 10 * j + i``, H the k-th of ``HORIZON_EPOCHS``, the j-th layout.
HORIZON_EPOCHS = (10, 30)
HORIZON_LAYOUTS = {"uniform": {}, "clustered": {"md_layout": "clustered"}}
HORIZON_SEED = 900
HORIZON_PER = 2

#: The fleet families (version 2): name -> (seed base, overrides); each has the instances
#: of seeds ``base .. base + FLEET_PER - 1`` with every fleet size of ``FLEET_SIZES`` (the
#: same scenario seeds for every U, so a seed's MDs and tasks are the same for each U).
FLEET_FAMILIES = {"fleet-uniform": (1100, {}), "fleet-clustered": (1110, {"md_layout": "clustered"})}
FLEET_SIZES = (2, 3, 4)
FLEET_PER = 3
#: The fleet-mission families (version 2): name -> (seed base, overrides); each has the
#: instances of seeds ``base .. base + FLEET_MISSION_PER - 1`` with every fleet size of
#: ``FLEET_MISSION_SIZES``, on the paper's area and MDs with a coarse grid
#: (``FLEET_MISSION_GRID``: 20 x 20 cells of 500 m, the paper's 20-30 % of them blocked),
#: where the certified placement of U = 3 takes seconds, not the minutes of the 100 x 100 grid.
#: The bases are the first seeds of two in a row whose U = 3 placement certified within 40 s
#: (docs/bench.md "Fleet-mission families": uniform 1201, clustered 1210 and 1212 took minutes).
FLEET_MISSION_GRID = {"G": 20, "N_o_min": 80, "N_o_max": 120}
FLEET_MISSION_FAMILIES = {"fleet-mission-uniform": (1202, FLEET_MISSION_GRID),
                          "fleet-mission-clustered": (1213, {**FLEET_MISSION_GRID, "md_layout": "clustered"})}
FLEET_MISSION_SIZES = (2, 3)
FLEET_MISSION_PER = 2
#: The stream of a fleet instance's drawn positions: ``default_rng([POSITION_SEED, seed,
#: FLEET_POSITION_STREAM])``, apart from the one-UAV drawn points and the scenario's streams.
FLEET_POSITION_STREAM = int.from_bytes(b"fleet-at", "big")

#: The families of each version, in the set's order (a later version keeps every earlier family).
FAMILIES_OF = {VERSION_1: (*ASSIGNMENT_FAMILIES, "eps", "scale", "paths", *MISSION_FAMILIES)}
FAMILIES_OF[VERSION_2] = (*FAMILIES_OF[VERSION_1], "horizon", *FLEET_FAMILIES, *FLEET_MISSION_FAMILIES)
#: Every family of any version.
FAMILIES = FAMILIES_OF[VERSION_2]


def drawn_position(scenario: Scenario, seed: int) -> list[float]:
    """A uniform point of ``[0, S)^2`` in a free cell, from ``default_rng([POSITION_SEED, seed])``."""
    return free_point(scenario, np.random.default_rng([POSITION_SEED, seed]))


def drawn_fleet_positions(scenario: Scenario, seed: int, n_uav: int) -> list[list[float]]:
    """``n_uav`` points drawn one after the other by ``near_md_point`` from
    ``default_rng([POSITION_SEED, seed, FLEET_POSITION_STREAM])``: a fleet's positions are
    the first U of a larger fleet's of the same seed."""
    rng = np.random.default_rng([POSITION_SEED, seed, FLEET_POSITION_STREAM])
    return [near_md_point(scenario, rng) for _ in range(n_uav)]


def near_md_point(scenario: Scenario, rng: np.random.Generator) -> list[float]:
    """A uniform point of the disc of radius ``R_comm / 2`` around an MD drawn uniformly,
    both drawn again until the point lies in ``[0, S)^2`` and in a free cell (docs/bench.md
    "Positions": every UAV of a fleet is within link range of some MD, and the fleet
    follows the MDs' density)."""
    grid, p = scenario.grid, scenario.params
    while True:
        md = scenario.mds[rng.integers(scenario.K)]
        radius, angle = p.R_comm / 2 * np.sqrt(rng.uniform()), rng.uniform(0.0, 2 * np.pi)
        point = md + radius * np.array([np.cos(angle), np.sin(angle)])
        if np.all((point >= 0.0) & (point < p.S)) and grid.is_free(grid.cell_of(point)):
            return [float(v) for v in point]


def free_point(scenario: Scenario, rng: np.random.Generator) -> list[float]:
    """Uniform points of ``[0, S)^2`` drawn from ``rng`` until one lies in a free cell."""
    grid, S = scenario.grid, scenario.params.S
    while True:
        point = rng.uniform(0.0, S, size=2)
        if grid.is_free(grid.cell_of(point)):
            return [float(v) for v in point]


def _assignment(family: str, seed: int, overrides: dict, drawn: bool, label: str | None = None) -> Instance:
    """An assignment instance; its id is ``<label>-s<seed>-start`` or ``-q`` (a drawn point)."""
    recipe = {"preset": "paper", "seed": seed, "overrides": dict(overrides)}
    scen = build_scenario(recipe)
    recipe["at"] = drawn_position(scen, seed) if drawn else [float(v) for v in scen.uav_start]
    where = "q" if drawn else "start"
    return Instance(id=f"{label or family}-s{seed}-{where}", family=family, kind="assignment", recipe=recipe)


def _assignment_family(family: str, base: int, overrides: dict, n_start: int, n_drawn: int) -> list[Instance]:
    return ([_assignment(family, base + k, overrides, False) for k in range(n_start)]
            + [_assignment(family, base + n_start + k, overrides, True) for k in range(n_drawn)])


def _eps_family() -> list[Instance]:
    return [_assignment("eps", EPS_SEED + 10 * k + j, {"eps": eps}, drawn, label=f"eps{eps:g}")
            for k, eps in enumerate(EPS_VALUES) for j, drawn in enumerate((False, False, True))]


def _scale_family() -> list[Instance]:
    return [_assignment("scale", SCALE_SEED + 10 * k + j, {"K": K, "R_comm": 8000}, False, label=f"scale-K{K}")
            for k, K in enumerate(SCALE_K) for j in range(2)]


def _path_family() -> list[Instance]:
    out = []
    for name, n in PATH_ROWS.items():
        rows = load_movingai_scen(movingai_scen(name))
        for index in np.unique(np.round(np.linspace(0.5, 1.0, n) * (len(rows) - 1)).astype(int)):
            row = rows[int(index)]
            recipe = {"map": name, "scen_row": int(index), "start": list(row.start), "goal": list(row.goal),
                      "optimal_length": row.optimal_length}
            out.append(Instance(id=f"path-{name}-r{int(index)}", family="paths", kind="path", recipe=recipe))
    return out


def _mission_family(family: str, base: int, overrides: dict, n: int) -> list[Instance]:
    return [Instance(id=f"{family}-s{base + k}", family=family, kind="mission",
                     recipe={"preset": "paper", "seed": base + k, "overrides": dict(overrides)}) for k in range(n)]


def _horizon_family() -> list[Instance]:
    return [Instance(id=f"horizon-H{H}-{layout}-s{seed}", family="horizon", kind="horizon",
                     recipe={"preset": "paper", "seed": seed, "overrides": dict(overrides), "epochs": H})
            for k, H in enumerate(HORIZON_EPOCHS) for j, (layout, overrides) in enumerate(HORIZON_LAYOUTS.items())
            for seed in range(HORIZON_SEED + 100 * k + 10 * j, HORIZON_SEED + 100 * k + 10 * j + HORIZON_PER)]


def _fleet_family(family: str, base: int, overrides: dict) -> list[Instance]:
    """Ids ``<family>-U<U>-s<seed>-q``: the seed's scenario with ``n_uav = U`` at U drawn points."""
    out = []
    for U in FLEET_SIZES:
        for seed in range(base, base + FLEET_PER):
            recipe = {"preset": "paper", "seed": seed, "overrides": {**overrides, "n_uav": U}}
            recipe["at"] = drawn_fleet_positions(build_scenario(recipe), seed, U)
            out.append(Instance(id=f"{family}-U{U}-s{seed}-q", family=family, kind="fleet-assignment", recipe=recipe))
    return out


def _fleet_mission_family(family: str, base: int, overrides: dict) -> list[Instance]:
    """Ids ``<family>-U<U>-s<seed>``: the seed's scenario with ``n_uav = U`` (its own starts)."""
    return [Instance(id=f"{family}-U{U}-s{seed}", family=family, kind="fleet-mission",
                     recipe={"preset": "paper", "seed": seed, "overrides": {**overrides, "n_uav": U}})
            for U in FLEET_MISSION_SIZES for seed in range(base, base + FLEET_MISSION_PER)]


def _version_2_families() -> list[Instance]:
    out = _horizon_family()
    for family, (base, overrides) in FLEET_FAMILIES.items():
        out += _fleet_family(family, base, overrides)
    for family, (base, overrides) in FLEET_MISSION_FAMILIES.items():
        out += _fleet_mission_family(family, base, overrides)
    return out


def definitions(version: str = VERSION_1) -> list[Instance]:
    """Every instance of ``version``, in the set's order (the build's input)."""
    out = _version_1() + (_version_2_families() if version == VERSION_2 else [])
    ids = [i.id for i in out]
    if len(set(ids)) != len(ids):
        raise AssertionError("instance ids must be unique")
    return out


def _version_1() -> list[Instance]:
    out = []
    for family, (base, overrides, n_start, n_drawn) in ASSIGNMENT_FAMILIES.items():
        out += _assignment_family(family, base, overrides, n_start, n_drawn)
    out += _eps_family() + _scale_family() + _path_family()
    for family, (base, overrides, n) in MISSION_FAMILIES.items():
        out += _mission_family(family, base, overrides, n)
    return out


def select(instances, family: str | None) -> list[Instance]:
    """The instances of ``family`` (all when None); InputError naming the families otherwise."""
    if family is None:
        return list(instances)
    instances = list(instances)
    chosen = [i for i in instances if i.family == family]
    if not chosen:
        families = dict.fromkeys(i.family for i in instances)
        raise InputError(f"--family: unknown family {family!r} (expected one of {', '.join(families)})")
    return chosen
