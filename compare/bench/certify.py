"""The certificate of one instance: best-known answer, its value, the dual bound and its data.

- ``assignment``: ``formulations.assignment.best`` at the instance's position (seed 0).
  The bound is ``max(L(lam, mu), MILP)``: ``L`` the weak-duality value
  ``percell.lagrangian`` at the stored multipliers (``n_levels`` channel levels), which
  ``verify`` recomputes in float64 from them alone; ``MILP`` HiGHS's proven dual bound of
  ``exact``'s MILP (minus its margin), which can only be recomputed by re-running the
  deterministic ``exact`` (``verify --deep``). ``bound_source`` says which one is larger.
- ``path``: the exact planner's R optimum (``formulations.paths.exact``, a Dijkstra over
  the heading graph: the bound equals the value), the octile optimum (ours and Moving AI's
  ``optimalLength``) and the Euclidean bound (``formulations.paths.euclid``), which
  ``verify --deep`` recompute by re-running those deterministic planners.
- ``mission``: ``formulations.mission.global_stop`` with ``best`` (seed 0): ``L_glob``, its
  stop and decision, and the branch and bound's certified lower bound (re-run by ``verify
  --deep``).

``solved``: the relative gap is at most ``SOLVED_GAP`` and the proving procedure reported
optimality (HiGHS for assignments, the planner's Dijkstra, the global search finished).
"""

from __future__ import annotations

import time

import numpy as np

from compare.bench import SOLVED_GAP
from compare.bench.answers import PATH_PHI, compact_decision, judge_decision
from compare.bench.instances import Instance, build_scenario, map_grid
from formulations.assignment import best, exact, percell
from formulations.assignment.relax import RelaxSettings
from formulations.core.model import links
from formulations.core.result import relative_gap
from formulations.mission import global_stop
from formulations.paths import euclid
from formulations.paths import exact as exact_planner

#: Seed of the certifying runs (``best`` and the global stop are seeded).
CERT_SEED = 0


def certify(inst: Instance) -> dict:
    """The certificate of ``inst`` (module doc), with ``time_s`` its wall time (s)."""
    started = time.perf_counter()
    cert = {"assignment": _assignment, "path": _path, "mission": _mission}[inst.kind](inst)
    cert["time_s"] = time.perf_counter() - started
    return cert


def lagrangian_value(scen, at, lam: float, mu: float, n_levels: int) -> float:
    """The weak-duality bound ``percell.lagrangian`` at ``lam, mu`` on ``n_levels`` levels."""
    pt = percell.per_task(scen, links(scen, at), n_levels)
    return float(percell.lagrangian(scen, pt, lam, mu).value)


def _assignment(inst: Instance) -> dict:
    scen = build_scenario(inst.recipe)
    at = inst.position()
    res = best.solve(scen, at=at, rng=CERT_SEED)
    verdict = judge_decision(scen, res.decision.to_json(), at)
    lam, mu = float(res.info["relax_lam"]), float(res.info["relax_mu"])
    n_levels = RelaxSettings().n_levels
    lagr = lagrangian_value(scen, at, lam, mu, n_levels)
    bound = float(res.lower_bound)
    gap = relative_gap(verdict.objective, bound)
    proven = res.info.get("milp_status") == "optimal"
    return {
        "value": verdict.objective, "decision": compact_decision(res.decision),
        "bound": bound, "bound_source": "milp" if bound > lagr else "lagrangian",
        "lagrangian": {"lam": lam, "mu": mu, "n_levels": n_levels, "value": lagr},
        "proof": {"procedure": "best", "milp_status": res.info.get("milp_status")},
        "gap": gap, "solved": bool(proven and gap <= SOLVED_GAP),
    }


def _path(inst: Instance) -> dict:
    grid = map_grid(inst.recipe["map"])
    start, goal = inst.recipe["start"], inst.recipe["goal"]
    octile = exact_planner.plan(grid, start, goal, settings=exact_planner.ExactSettings(octile=True))
    opt = exact_planner.plan(grid, start, goal, settings=exact_planner.ExactSettings(phi=PATH_PHI))
    bound = euclid.plan(grid, start, goal)
    cells = grid.cell_of(np.asarray(opt.path)).tolist()
    return {
        "value": float(opt.R), "path": cells, "bound": float(opt.R), "bound_source": "exact-planner",
        "octile": {"value": float(octile.length), "movingai": float(inst.recipe["optimal_length"])},
        "euclid_bound": float(bound.lower_bound),
        "proof": {"procedure": "paths.exact", "status": opt.status},
        "gap": 0.0, "solved": opt.status == "optimal",
    }


def _mission(inst: Instance) -> dict:
    scen = build_scenario(inst.recipe)
    res = global_stop.solve(scen, assign="best", rng=CERT_SEED)
    gap = relative_gap(res.L, res.lower_bound)
    return {
        "value": float(res.L), "stop_cell": None if res.stop_cell is None else list(res.stop_cell),
        "decision": compact_decision(res.result.decision),
        "bound": float(res.lower_bound), "bound_source": "global-stop",
        "proof": {"procedure": "mission.global_stop", "status": res.status, "assign": "best", "seed": CERT_SEED},
        "gap": gap, "solved": bool(res.status == "optimal" and gap <= SOLVED_GAP),
    }


def deep_bound(inst: Instance) -> float:
    """The bound re-derived by re-running the deterministic proving procedure (``verify --deep``)."""
    if inst.kind == "assignment":
        scen = build_scenario(inst.recipe)
        return float(exact.solve(scen, at=inst.position()).lower_bound)
    if inst.kind == "path":
        grid = map_grid(inst.recipe["map"])
        return float(exact_planner.plan(grid, inst.recipe["start"], inst.recipe["goal"],
                                        settings=exact_planner.ExactSettings(phi=PATH_PHI)).R)
    return float(global_stop.solve(build_scenario(inst.recipe), assign="best", rng=CERT_SEED).lower_bound)
