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
import scipy.sparse as sp

from formulations import percell
from formulations.model import Scenario, links
from formulations.result import IterationRecord, SolveResult, Stopwatch


@dataclass(frozen=True, kw_only=True)
class RelaxSettings:
    """``n_levels`` channel levels of the staircase, ``n_channel_cuts`` lines per task."""

    n_levels: int = 600
    n_channel_cuts: int = 128
    solver: str = "CLARABEL"


def cli_settings(time_limit):
    return RelaxSettings()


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
    p = scenario.params
    pt = percell.per_task(scenario, link, settings.n_levels)
    cu = percell.cuts(scenario, pt, settings.n_channel_cuts)
    n = scenario.n_tasks
    if n == 0:
        return Relaxation(bound=percell.lagrangian(scenario, pt, 0.0, 0.0), solver_objective=0.0,
                          solver_status="optimal", x=np.zeros((0, 3)), channels=np.zeros(0),
                          f_uav=np.zeros(0), per_task=pt, cuts=cu)
    can = pt.can.astype(float)
    x = cp.Variable((n, 3), nonneg=True)
    C = cp.Variable(n, nonneg=True)
    t = cp.Variable(n, nonneg=True)
    F = cp.Variable(n, nonneg=True)
    d1 = cp.Variable(n, nonneg=True)
    d2 = cp.Variable(n, nonneg=True)
    xm, xu, xd = x[:, 0], x[:, 1], x[:, 2]
    off = xu + xd
    S = cu.slope.shape[1]
    rep = sp.kron(sp.eye(n), np.ones((S, 1)), format="csr")  # (n S, n): task of each line
    fmin, fmax, FU = p.f_uav_min / 1e9, p.f_uav_max / 1e9, p.F_U / 1e9
    kap = p.kappa_uav * 1e27
    cG = scenario.c / 1e9
    budget_C = cp.sum(C) <= p.N_c
    budget_F = cp.sum(F) <= FU
    cons = [
        cp.sum(x, axis=1) == 1, xu <= can, xd <= can,
        C >= p.C_min * off, C <= cu.C_hi * off,
        rep @ t >= cp.multiply(cu.b.reshape(-1), rep @ off) - cp.multiply(cu.slope.reshape(-1), rep @ C),
        F >= fmin * xu, F <= fmax * xu,
        cp.SOC(d1 + F, cp.vstack([2 * xu, d1 - F]), axis=0),   # d1 >= xu^2 / F
        cp.SOC(d2 + xu, cp.vstack([2 * F, d2 - xu]), axis=0),  # d2 >= F^2 / xu
        budget_C, budget_F,
    ]
    md = np.where(np.isfinite(pt.md), pt.md, 0.0)
    objective = md @ xm + cp.sum(t) + cG @ d1 + p.eps * kap * (cG @ d2) + pt.dc @ xd
    prob = cp.Problem(cp.Minimize(objective), cons)
    try:
        prob.solve(solver=settings.solver)
        status = prob.status
    except cp.error.SolverError as exc:
        status = f"solver_error: {exc}"
    ok = status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
    lam = float(budget_C.dual_value) if ok else 0.0
    mu = float(budget_F.dual_value) / 1e9 if ok else 0.0
    bound = percell.lagrangian(scenario, pt, lam, mu)  # at zero multipliers if the solver failed
    return Relaxation(
        bound=bound, solver_objective=float(prob.value) if ok else None, solver_status=str(status),
        x=np.clip(x.value, 0, 1) if ok else None, channels=C.value if ok else None,
        f_uav=F.value * 1e9 if ok else None, per_task=pt, cuts=cu,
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
