"""The certificates of the kinds ``assignment`` (and ``fleet-assignment``), ``path``,
``mission`` and ``fleet-mission``: best-known answer, its value, the dual bound and its data, their deep
re-proof, and the checks of a stored certificate beyond the common ones (``compare.benchset.kinds`` names them per kind;
``compare.benchset.horizon`` holds the ``horizon`` kind's).

- ``assignment``: ``formulations.assignment.best`` at the instance's position (seed 0).
  The bound is ``max(L(lam, mu), MILP)``: ``L`` the weak-duality value
  ``percell.lagrangian`` at the stored multipliers (``n_levels`` channel levels), which
  ``verify`` recomputes in float64 from them alone; ``MILP`` HiGHS's proven dual bound of
  ``exact``'s MILP (minus its margin), which can only be recomputed by re-running the
  deterministic ``exact`` (``verify --deep``). ``bound_source`` says which one is larger.
  A ``fleet-assignment`` is certified the same way at its U positions (docs/model.md
  section 12): ``lam`` and ``mu`` are then lists, one price per UAV, and the decision
  holds ``uav``.
- ``path``: the exact planner's R optimum (``formulations.paths.exact``, a Dijkstra over
  the heading graph: the bound equals the value), the octile optimum (ours and Moving AI's
  ``optimalLength``) and the Euclidean bound (``formulations.paths.euclid``), which
  ``verify --deep`` recompute by re-running those deterministic planners.
- ``mission``: ``formulations.mission.global_stop`` with ``best`` (seed 0): ``L_glob``, its
  stop and decision, and the branch and bound's certified lower bound (re-run by ``verify
  --deep``).
- ``fleet-mission``: ``formulations.mission.fleet_stop`` with ``best`` (seed 0): the
  fleet's ``L_glob``, its stop cells per UAV (null: the UAV's start) and decision (with
  ``uav``), the branch and bound's certified lower bound (re-run by ``verify --deep``), and
  in ``proof`` the tuples solved (``n_solves``) against those that exist (``n_tuples``).

``solved``: the relative gap is at most ``SOLVED_GAP`` and the proving procedure reported
optimality (HiGHS for assignments, the planner's Dijkstra, the global search finished).
"""

from __future__ import annotations

import math

import numpy as np

from compare.benchset import SOLVED_GAP
from compare.benchset.answers import PATH_PHI, compact_decision, judge_decision
from compare.benchset.instances import Instance, build_scenario, map_grid
from formulations.assignment import best, exact, percell
from formulations.assignment.relax import RelaxSettings
from formulations.core.model import links
from formulations.core.result import relative_gap
from formulations.mission import fleet_stop, global_stop
from formulations.paths import euclid
from formulations.paths import exact as exact_planner

#: Seed of the certifying runs (``best`` and the global stop are seeded).
CERT_SEED = 0
#: Relative tolerance of a recomputed value or bound (float64 sums in another order, other BLAS).
RTOL = 1e-9
#: Absolute tolerance against Moving AI's ``optimalLength`` (printed with 8 decimals).
MOVINGAI_ATOL = 1e-6


def close(a: float, b: float, rtol: float = RTOL) -> bool:
    return math.isclose(a, b, rel_tol=rtol, abs_tol=rtol)


def lagrangian_value(scen, at, lam: float, mu: float, n_levels: int) -> float:
    """The weak-duality bound ``percell.lagrangian`` at ``lam, mu`` on ``n_levels`` levels."""
    pt = percell.per_task(scen, links(scen, at), n_levels)
    return float(percell.lagrangian(scen, pt, lam, mu).value)


def certify_assignment(inst: Instance) -> dict:
    scen = build_scenario(inst.recipe)
    at = inst.position()
    res = best.solve(scen, at=at, rng=CERT_SEED)
    verdict = judge_decision(scen, res.decision.to_json(), at)
    lam, mu = stored_prices(res.info["relax_lam"]), stored_prices(res.info["relax_mu"])
    n_levels = RelaxSettings().n_levels
    lagr = lagrangian_value(scen, at, lam, mu, n_levels)
    bound = float(res.lower_bound)
    gap = relative_gap(verdict.objective, bound)
    proven = res.info.get("milp_status") == "optimal"
    return {
        "value": verdict.objective, "decision": compact_decision(res.decision, scen.n_uav),
        "bound": bound, "bound_source": "milp" if bound > lagr else "lagrangian",
        "lagrangian": {"lam": lam, "mu": mu, "n_levels": n_levels, "value": lagr},
        "proof": {"procedure": "best", "milp_status": res.info.get("milp_status")},
        "gap": gap, "solved": bool(proven and gap <= SOLVED_GAP),
    }


def stored_prices(price):
    """A budget price as the certificate stores it: one number for one UAV, a list of one
    per UAV for a fleet (``best``'s ``relax_lam``/``relax_mu`` are tuples then)."""
    return float(price) if np.ndim(price) == 0 else [float(v) for v in price]


def certify_path(inst: Instance) -> dict:
    grid = map_grid(inst.recipe["map"])
    start, goal = inst.recipe["start"], inst.recipe["goal"]
    octile = exact_planner.plan(grid, start, goal, settings=exact_planner.ExactPathSettings(octile=True))
    opt = exact_planner.plan(grid, start, goal, settings=exact_planner.ExactPathSettings(phi=PATH_PHI))
    bound = euclid.plan(grid, start, goal)
    cells = grid.cell_of(np.asarray(opt.path)).tolist()
    return {
        "value": float(opt.R), "path": cells, "bound": float(opt.R), "bound_source": "exact-planner",
        "octile": {"value": float(octile.length), "movingai": float(inst.recipe["optimal_length"])},
        "euclid_bound": float(bound.lower_bound),
        "proof": {"procedure": "paths.exact", "status": opt.status},
        "gap": 0.0, "solved": opt.status == "optimal",
    }


def certify_mission(inst: Instance) -> dict:
    scen = build_scenario(inst.recipe)
    res = global_stop.solve(scen, assign="best", seed=CERT_SEED)
    stop = {"stop_cell": None if res.stop_cell is None else list(res.stop_cell)}
    return _stop_certificate(res, stop, compact_decision(res.result.decision), "global-stop")


def certify_fleet_mission(inst: Instance) -> dict:
    scen = build_scenario(inst.recipe)
    res = fleet_stop.solve(scen, assign="best", seed=CERT_SEED)
    stops = {"stop_cells": [None if c is None else [int(v) for v in c] for c in res.stop_cells]}
    return _stop_certificate(res, stops, compact_decision(res.result.decision, scen.n_uav), "fleet-stop",
                             products={"n_solves": res.n_solves, "n_tuples": res.n_tuples})


def _stop_certificate(res, stops: dict, decision: dict, source: str, products: dict | None = None) -> dict:
    """The certificate of a certified stop search's result ``res`` (``global_stop`` or
    ``fleet_stop``, run with ``best`` and ``CERT_SEED``): its ``L``, the ``stops`` (the
    answer's stop field), the compact ``decision``, the proven bound and the search's
    ``products`` (a fleet's: tuples solved against the tuples that exist) in ``proof``."""
    gap = relative_gap(res.L, res.lower_bound)
    procedure = f"mission.{source.replace('-', '_')}"
    return {
        "value": float(res.L), **stops, "decision": decision,
        "bound": float(res.lower_bound), "bound_source": source,
        "proof": {"procedure": procedure, "status": res.status, "assign": "best", "seed": CERT_SEED, **(products or {})},
        "gap": gap, "solved": bool(res.status == "optimal" and gap <= SOLVED_GAP),
    }


def deep_assignment(inst: Instance) -> float:
    """The MILP bound of the deterministic ``exact`` re-run (``verify --deep``)."""
    return float(exact.solve(build_scenario(inst.recipe), at=inst.position()).lower_bound)


def deep_path(inst: Instance) -> float:
    """The exact planner's R optimum re-run (``verify --deep``)."""
    grid = map_grid(inst.recipe["map"])
    return float(exact_planner.plan(grid, inst.recipe["start"], inst.recipe["goal"],
                                    settings=exact_planner.ExactPathSettings(phi=PATH_PHI)).R)


def deep_mission(inst: Instance) -> float:
    """The global stop's certified bound re-run (``verify --deep``)."""
    return float(global_stop.solve(build_scenario(inst.recipe), assign="best", seed=CERT_SEED).lower_bound)


def deep_fleet_mission(inst: Instance) -> float:
    """The certified placement's bound re-run (``verify --deep``)."""
    return float(fleet_stop.solve(build_scenario(inst.recipe), assign="best", seed=CERT_SEED).lower_bound)


def assignment_checks(inst: Instance, scen, c: dict) -> list[str]:
    """``L(lam, mu)`` recomputed from the stored multipliers, and ``bound >= L`` (equal when
    the bound's source is the Lagrangian)."""
    lg = c["lagrangian"]
    value = lagrangian_value(scen, inst.position(), lg["lam"], lg["mu"], lg["n_levels"])
    out = []
    if not close(value, lg["value"]):
        out.append(f"lagrangian: stored {lg['value']!r}, recomputed {value!r} at lam={lg['lam']!r}, mu={lg['mu']!r}")
    if c["bound_source"] == "lagrangian" and not close(value, c["bound"]):
        out.append(f"bound: stored {c['bound']!r}, the Lagrangian gives {value!r}")
    if not c["bound"] >= value * (1 - RTOL) - RTOL:
        out.append(f"bound: {c['bound']!r} is below the Lagrangian {value!r}")
    return out


def path_checks(inst: Instance, scen, c: dict) -> list[str]:
    """``euclid_bound <= octile optimum <= R`` and our octile optimum against Moving AI's."""
    out = []
    octile = c["octile"]
    if not abs(octile["value"] - octile["movingai"]) <= MOVINGAI_ATOL * max(1.0, octile["movingai"]):
        out.append(f"octile: ours {octile['value']!r}, Moving AI's optimalLength {octile['movingai']!r}")
    if not c["euclid_bound"] <= octile["value"] * (1 + RTOL) <= c["value"] * (1 + 2 * RTOL):
        out.append(f"paths: euclid {c['euclid_bound']!r} <= octile {octile['value']!r} <= R {c['value']!r} fails")
    return out


def no_checks(inst: Instance, scen, c: dict) -> list[str]:
    """A kind whose certificate holds no data beyond the common fields."""
    return []
