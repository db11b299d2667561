"""``exact``: the joint problem as a mixed-integer linear program, solved by HiGHS.

The MILP is the relaxation of ``formulations.assignment.relax`` with the sites kept binary and the UAV
compute perspective replaced by its tangent cuts (linear in ``x_UAV`` and ``F``), so it is
a pure MILP with a proven dual bound (docs/formulations.md, section 5). Per task it carries
the ``n_milp_cuts`` staircase lines nearest to the relaxation's channel price (``milp_cuts``):

    min  sum_i md_i x_MD,i + t_i + tU_i + dc_i x_DC,i
    s.t. x_i in {0,1}^3 one-hot (UAV/DC only where the link allows),
         t_i >= b_is o_i - slope_is C_i,  C_min o_i <= C_i <= l_{m-1} o_i,  o_i = x_UAV,i + x_DC,i,
         tU_i >= (h(f0) - f0 h'(f0)) x_UAV,i + h'(f0) F_i  (tangents),  f_min x_UAV <= F <= f_max x_UAV,
         sum C <= N_c, sum F <= F_U.

Every feasible point of the continuous problem maps to a feasible MILP point of no larger
cost, so the MILP's dual bound is a lower bound on S*(q). The incumbent's sites are then
polished by ``formulations.assignment.nlp`` in the EXACT model (shared powers and frequencies) and
re-evaluated; the gap ``objective - lower_bound`` is the stated tolerance, and it contains
the discretization sandwich (staircase and cut width), reported as ``info["gap"]``.

HiGHS is called through ``scipy.optimize.milp`` (the same HiGHS library as ``highspy``;
``highspy.Highs()`` prints a banner on stdout, which would break ``--json``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp

from formulations.assignment import nlp, percell, program
from formulations.core.model import Decision, Scenario, fleet_sites, links
from formulations.assignment.relax import RelaxSettings, relaxation
from formulations.core.deadline import NEVER, Deadline
from formulations.core.log import get_logger, solver_output
from formulations.core.result import (OPTIMALITY_TOLERANCE, IterationRecord, SolveResult, Stopwatch, certified,
                                      certified_status, relative_gap)
from formulations.core.ranges import Range
from formulations.core.settings import Settings, setting
from formulations.core.termination import TIMED, Termination, with_time_limit

log = get_logger(__name__)

#: Relative margin subtracted from HiGHS's dual bound (its feasibility tolerances are 1e-7).
MILP_MARGIN = 1e-6


#: What ``optimality_gap`` accepts (``exact``, ``best``): no wider than the tolerance that
#: status ``optimal`` needs whatever the settings (``OPTIMALITY_TOLERANCE``), its default.
OPTIMALITY_GAP = Range(lo=0.0, hi=OPTIMALITY_TOLERANCE)


@dataclass(frozen=True, kw_only=True)
class ExactSettings(Settings):
    """``termination.time_limit`` in seconds (None: none); ``mip_rel_gap`` HiGHS's stopping
    gap; ``optimality_gap``: status ``optimal`` needs a final certified gap at most this, and
    never more than ``OPTIMALITY_TOLERANCE`` (``formulations.core.result``) whatever it is;
    ``n_milp_cuts``: staircase lines per task in the MILP (``milp_cuts``); ``relax``: the
    relaxation's settings."""

    termination: Termination = setting(Termination(), uses=TIMED)
    mip_rel_gap: float = setting(1e-7, Range(lo=0.0, hi=1.0))
    optimality_gap: float = setting(OPTIMALITY_TOLERANCE, OPTIMALITY_GAP)
    n_milp_cuts: int = setting(8, Range(lo=1, hi=10_000, integer=True), scales="tasks")
    relax: RelaxSettings = setting(RelaxSettings())


@dataclass(frozen=True, kw_only=True, eq=False)
class MilpSolution:
    """HiGHS's answer: ``status`` optimal/time_limit/error, sites and UAVs (None without
    incumbent), proven ``bound`` (margin applied; None without one), channels/f_uav of the
    incumbent."""

    status: str
    site: np.ndarray | None
    bound: float | None
    milp_objective: float | None
    channels: np.ndarray | None
    f_uav: np.ndarray | None
    message: str
    uav: np.ndarray | None = None


def solve_milp(scenario: Scenario, pt: percell.PerTask, cu: percell.Cuts, *, time_limit=None, mip_rel_gap=1e-7) -> MilpSolution:
    """Build (``formulations.assignment.program``) and solve the MILP of the module doc."""
    n = scenario.n_tasks
    if n == 0:
        return MilpSolution(status="optimal", site=np.zeros(0, dtype=np.int64), bound=0.0, milp_objective=0.0,
                            channels=np.zeros(0), f_uav=np.zeros(0), message="empty batch", uav=np.zeros(0, np.int64))
    lp = program.build(scenario, pt, cu, uav_tangents=True)
    integrality = np.zeros(len(lp.cost))
    integrality[np.concatenate([lp.col(program.XM), lp.col(program.XU), lp.col(program.XD)])] = 1
    options = {"disp": solver_output(log), "mip_rel_gap": mip_rel_gap}
    if time_limit is not None:
        options["time_limit"] = float(time_limit)
    res = milp(lp.cost, constraints=LinearConstraint(lp.A, lp.lo, lp.hi), integrality=integrality,
               bounds=Bounds(np.zeros(len(lp.cost)), lp.ub), options=options)
    status = {0: "optimal", 1: "time_limit"}.get(res.status, "error")
    log.debug("MILP of %d tasks (HiGHS): %s, %s", n, status, res.message)
    bound = getattr(res, "mip_dual_bound", None)
    bound = None if bound is None or not np.isfinite(bound) else float(bound) - MILP_MARGIN * abs(float(bound))
    if res.x is None:
        return MilpSolution(status=status, site=None, bound=bound, milp_objective=None, channels=None, f_uav=None, message=str(res.message))
    site, uav, channels, f_uav = incumbent_of(scenario, pt, lp, res.x)
    return MilpSolution(status=status, site=site, bound=bound, milp_objective=float(res.fun),
                        channels=channels, f_uav=f_uav * 1e9, message=str(res.message), uav=uav)


def incumbent_of(scenario: Scenario, pt: percell.PerTask, lp: program.LinearProgram, z: np.ndarray):
    """Sites, UAVs, channels and UAV frequencies (GHz) per task of the MILP point ``z``: each
    task at its largest entry among its blocks' ``x_MD``, ``x_UAV``, ``x_DC`` (the ``2U + 1``
    sites of ``model.fleet_sites``), with the channels and frequency of the chosen UAV's block."""
    n, U = scenario.n_tasks, pt.n_uav
    xs = z.reshape(lp.n, program.NV)
    task, uav = pt.task[lp.pairs], pt.uav[lp.pairs]
    x = np.zeros((n, 2 * U + 1))
    np.add.at(x, (task, 0), xs[:, program.XM])
    x[task, 1 + 2 * uav], x[task, 2 + 2 * uav] = xs[:, program.XU], xs[:, program.XD]
    site, chosen = fleet_sites(np.argmax(x, axis=1))
    per_uav = np.zeros((2, n, U))
    per_uav[0, task, uav], per_uav[1, task, uav] = xs[:, program.CC], xs[:, program.FF]
    return site, chosen, per_uav[0, np.arange(n), chosen], per_uav[1, np.arange(n), chosen]


def milp_cuts(rel, n_lines: int = ExactSettings.n_milp_cuts) -> percell.Cuts:
    """The relaxation's cuts with, per pair, the ``n_lines`` staircase lines nearest to its
    UAV's channel price ``lam`` (``percell.near_price``): where the budgeted channels sit.
    Any subset of valid lines keeps the MILP a relaxation, so its dual bound stays valid."""
    return percell.near_price(rel.cuts, rel.per_task.pair_prices(rel.bound.lam), n_lines)


def incumbent_start(scenario: Scenario, sol: MilpSolution) -> Decision:
    """An NLP start from the MILP incumbent: its channels and UAV frequencies, maximal powers."""
    p = scenario.params
    n, K = scenario.n_tasks, scenario.K
    _, f_md = percell._compute_min(1.0, p.kappa_md, p.eps, p.f_md_min, p.f_md_max)
    return Decision(site=sol.site, uav=sol.uav, channels=np.clip(sol.channels, p.C_min, p.C_max),
                    p_md=np.full(K, p.p_md_max), f_md=np.full(K, float(f_md)), p_uav=np.full(n, p.p_uav_max),
                    f_uav=np.clip(sol.f_uav, p.f_uav_min, p.f_uav_max))


def polished_incumbent(scenario: Scenario, sol: MilpSolution, link, deadline: Deadline = NEVER) -> nlp.Polished:
    """The MILP incumbent's sites polished by the NLP from ``incumbent_start`` and the NLP's
    own starts, seeded with 0 (deterministic; ``best`` takes the same candidate)."""
    return nlp.polish_report(scenario, sol.site, link, incumbent_start(scenario, sol), rng=0, deadline=deadline,
                             uav=sol.uav)


def milp_limit(deadline: Deadline) -> float | None:
    """HiGHS's time limit: what is left before ``deadline`` (at least 1 ms), None without one."""
    left = deadline.remaining()
    return None if left is None else max(left, 1e-3)


def relax_within(settings, time_limit: float | None):
    """``settings.relax`` with the caller's time limit, so the relaxation (setup) counts too."""
    return settings.relax if time_limit is None else with_time_limit(settings.relax, time_limit)


def solve(scenario: Scenario, *, at=None, settings: ExactSettings | None = None, rng=None, callback=None) -> SolveResult:
    """The MILP optimum's sites, polished by the NLP, with the proven lower bound.

    ``lower_bound = max(relax's weak-duality bound, HiGHS's dual bound - margin)``. Status:
    ``optimal`` when HiGHS proved optimality and the certified gap is at most both
    ``optimality_gap`` and ``OPTIMALITY_TOLERANCE``; ``feasible`` when proved but wider
    (the message gives the gap); ``time_limit`` when HiGHS hit the limit (incumbent and
    bound, or null when it has none); ``error`` otherwise.
    """
    clock = Stopwatch()
    settings = settings or ExactSettings()
    time_limit = settings.termination.time_limit
    deadline = Deadline(time_limit)
    link = links(scenario, at)
    rel = relaxation(scenario, link, relax_within(settings, time_limit), method="exact")
    lb = rel.bound.value
    sol = solve_milp(scenario, rel.per_task, milp_cuts(rel, settings.n_milp_cuts), time_limit=milp_limit(deadline),
                     mip_rel_gap=settings.mip_rel_gap)
    if sol.bound is not None and sol.status != "error":
        lb = max(lb, sol.bound)
    info = {"milp_status": sol.status, "milp_message": sol.message, "milp_objective": sol.milp_objective,
            "milp_bound": sol.bound, "relax_bound": rel.bound.value}
    decision, objective, feasible, message = None, None, False, ""
    if sol.site is not None:
        rep = polished_incumbent(scenario, sol, link, deadline)
        decision = rep.decision
        objective, feasible = certified(scenario, decision, link)
        info["ipopt_success"] = rep.ipopt_success
    if decision is not None and not feasible:
        status = "error"
    elif sol.status == "optimal":
        info["gap"] = relative_gap(objective, lb)
        status, message = certified_status(objective, lb, settings.optimality_gap)
    else:
        status = sol.status
    if status == "feasible" and deadline.expired():
        status, message = "time_limit", ""  # not proven optimal, and the limit cut the relaxation or the polish
    if callback is not None and objective is not None:
        callback(IterationRecord(iteration=1, best_objective=objective, n_evaluations=1, elapsed_s=clock.elapsed()))
    return SolveResult(
        method="exact", status=status, message=message, objective=objective, lower_bound=lb, decision=decision,
        iterations=1, history=() if objective is None else (objective,), solve_time_s=clock.elapsed(),
        n_evaluations=1, at=link.at, info=info,
    )
