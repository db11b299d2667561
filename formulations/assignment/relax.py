"""``relax``: a certified lower bound on S*(q) from a convex relaxation (docs/formulations.md).

The relaxation (cvxpy, solved by Clarabel), in channels, GHz and seconds, per task i with
``o_i = x_UAV + x_DC``:

    min  sum_i  md_i x_MD,i + t_i + c_i x_UAV,i^2 / F_i + eps kappa_U' c_i F_i^2 / x_UAV,i + dc_i x_DC,i
    s.t. x_i in the simplex (x_UAV = x_DC = 0 where the MD cannot offload),
         t_i >= b_is o_i - slope_is C_i (channel staircase lines), C_min o_i <= C_i <= l_{m-1} o_i,
         f_min x_UAV,i <= F_i <= f_max x_UAV,i,  sum C <= N_c  (lam),  sum F <= F_U  (mu).

The number reported is not Clarabel's objective: it is the weak-duality value
``percell.lagrangian`` recomputed in float64 at Clarabel's multipliers ``lam``, ``mu`` of the
two budgets. Weak duality holds for any ``lam, mu >= 0``, so solver tolerances cannot make
it invalid (docs, section 4). Valid for the integer problem and the ``partial`` variant
(whose optimum equals the integer one, docs section 7).
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from formulations.assignment import percell, program
from formulations.core.model import Scenario, links
from formulations.core.result import IterationRecord, SolveResult, Stopwatch


@dataclass(frozen=True, kw_only=True)
class RelaxSettings:
    """``n_levels`` channel levels of the staircase, ``n_channel_cuts`` lines per task."""

    n_levels: int = 600
    n_channel_cuts: int = 128
    solver: str = "CLARABEL"


@dataclass(frozen=True, kw_only=True, eq=False)
class Relaxation:
    """What the relaxation yields: the certified bound, the multipliers, the relaxed point."""

    bound: percell.LagrangeBound
    solver_objective: float | None
    solver_status: str
    x: np.ndarray | None
    channels: np.ndarray | None
    f_uav: np.ndarray | None
    per_task: percell.PerTask
    cuts: percell.Cuts


def relaxation(scenario: Scenario, link, settings: RelaxSettings | None = None) -> Relaxation:
    """Build and solve the relaxation at ``link``'s position; certify by weak duality."""
    settings = settings or RelaxSettings()
    pt = percell.per_task(scenario, link, settings.n_levels)
    cu = percell.cuts(scenario, pt, settings.n_channel_cuts)
    n = scenario.n_tasks
    if n == 0:
        return Relaxation(bound=percell.lagrangian(scenario, pt, 0.0, 0.0), solver_objective=0.0,
                          solver_status="optimal", x=np.zeros((0, 3)), channels=np.zeros(0),
                          f_uav=np.zeros(0), per_task=pt, cuts=cu)
    lp = program.build(scenario, pt, cu, uav_tangents=False)
    z = cp.Variable(n * program.NV, nonneg=True)
    fin_lo, fin_hi = np.isfinite(lp.lo), np.isfinite(lp.hi)
    eq = fin_lo & fin_hi & (lp.lo == lp.hi)
    upper = fin_hi & ~eq
    budgets = np.zeros(len(lp.hi), dtype=bool)
    budgets[-2:] = True
    col = lp.col
    xu, F, u1, u2 = z[col(program.XU)], z[col(program.FF)], z[col(program.U1)], z[col(program.U2)]
    lower = fin_lo & ~eq
    budget_rows = cp.Constant(lp.A[budgets]) @ z <= lp.hi[budgets]
    cons = [
        lp.A[eq] @ z == lp.lo[eq],
        lp.A[lower] @ z >= lp.lo[lower],
        lp.A[upper & ~budgets] @ z <= lp.hi[upper & ~budgets],
        budget_rows,
        z <= np.where(np.isfinite(lp.ub), lp.ub, 1e6),
        cp.SOC(u1 + F, cp.vstack([2 * xu, u1 - F]), axis=0),   # u1 >= x_UAV^2 / F
        cp.SOC(u2 + xu, cp.vstack([2 * F, u2 - xu]), axis=0),  # u2 >= F^2 / x_UAV
    ]
    prob = cp.Problem(cp.Minimize(lp.cost @ z), cons)
    try:
        prob.solve(solver=settings.solver)
        status = prob.status
    except cp.error.SolverError as exc:
        status = f"solver_error: {exc}"
    ok = status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
    duals = np.asarray(budget_rows.dual_value, dtype=float).reshape(-1) if ok else np.zeros(2)
    lam, mu = float(duals[0]), float(duals[1]) / 1e9
    bound = percell.lagrangian(scenario, pt, lam, mu)  # at zero multipliers if the solver failed
    return Relaxation(
        bound=bound, solver_objective=float(prob.value) if ok else None, solver_status=str(status),
        x=np.clip(z.value.reshape(n, program.NV)[:, :3], 0, 1) if ok else None,
        channels=z.value[col(program.CC)] if ok else None,
        f_uav=z.value[col(program.FF)] * 1e9 if ok else None, per_task=pt, cuts=cu,
    )


def solve(scenario: Scenario, *, at=None, settings: RelaxSettings | None = None, rng=None, callback=None) -> SolveResult:
    """The certified lower bound at UAV position ``at`` (status ``bound``; no decision).

    A solver failure gives status ``error``; its ``lower_bound`` is then the weak-duality
    value at zero multipliers, which is still proven.
    """
    clock = Stopwatch()
    link = links(scenario, at)
    rel = relaxation(scenario, link, settings)
    lb = rel.bound.value
    if callback is not None:
        callback(IterationRecord(iteration=1, best_objective=lb, n_evaluations=0, elapsed_s=clock.elapsed()))
    ok = rel.solver_objective is not None
    return SolveResult(
        method="relax", status="bound" if ok else "error", objective=None, lower_bound=lb,
        iterations=1, history=(lb,), solve_time_s=clock.elapsed(), at=tuple(link.q.tolist()),
        info={"solver_status": rel.solver_status, "solver_objective": rel.solver_objective,
              "lam": rel.bound.lam, "mu": rel.bound.mu},
    )
