"""``relax``: a certified lower bound on S*(q) from a convex relaxation (docs/formulations.md).

The relaxation (cvxpy, solved by Clarabel), in channels, GHz and seconds, per task i with
``o_i = x_UAV + x_DC`` (for a fleet per (task, UAV) pair, with each UAV's budgets and
prices: docs/formulations.md section 9):

    min  sum_i  md_i x_MD,i + t_i + c_i x_UAV,i^2 / F_i + eps kappa_U' c_i F_i^2 / x_UAV,i + dc_i x_DC,i
    s.t. x_i in the simplex (tasks whose MD cannot offload stay on it and are left out),
         t_i >= b_is o_i - slope_is C_i (channel staircase lines), C_min o_i <= C_i <= l_{m-1} o_i,
         f_min x_UAV,i <= F_i <= f_max x_UAV,i,  sum C <= N_c  (lam),  sum F <= F_U  (mu).

The program carries ``n_conic_cuts`` of the ``n_channel_cuts`` staircase lines (``exact``
gets them all) and finite caps on its epigraph variables (``epigraph_caps``). The number
reported is not Clarabel's objective: it is the weak-duality value ``percell.lagrangian``
recomputed in float64 at multipliers ``lam``, ``mu`` of the two budgets: Clarabel's (zero
when it fails), improved by ``percell.improve_multipliers``, a search of the concave
staircase dual started there. Weak duality holds for any ``lam, mu >= 0``, so neither
solver tolerances nor the search can make it invalid (docs, section 4). Valid for the integer problem and the ``partial`` variant
(whose optimum equals the integer one, docs section 7).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations.assignment import fits, percell, program
from formulations.core.deadline import Deadline
from formulations.core.log import get_logger, solver_output
from formulations.core.model import Scenario, links
from formulations.core.result import IterationRecord, SolveResult, Stopwatch
from formulations.core.ranges import Range
from formulations.core.settings import Rule, Settings, setting
from formulations.core.termination import TIMED, Termination

#: ``Relaxation.solver_status`` when the time limit cut the relaxation.
TIME_LIMIT = "time_limit"

log = get_logger(__name__)


#: The conic solver the relaxation uses unless told otherwise (a dependency: always installed).
DEFAULT_SOLVER = "CLARABEL"


def conic_solvers() -> tuple[str, ...]:
    """The installed cvxpy solvers that take second-order cones (the relaxation's cones)."""
    import cvxpy as cp
    from cvxpy.reductions.solvers.defines import SOLVER_MAP_CONIC

    return tuple(n for n in cp.installed_solvers() if n in SOLVER_MAP_CONIC
                 and cp.SOC in SOLVER_MAP_CONIC[n].SUPPORTED_CONSTRAINTS)


@dataclass(frozen=True, kw_only=True)
class RelaxSettings(Settings):
    """``n_levels`` channel levels of the staircase, ``n_channel_cuts`` lines per task (the
    cuts handed to ``exact``/``best``'s MILP), ``n_conic_cuts`` of them in the conic program;
    ``improve``: search the staircase dual from the solver's multipliers
    (``percell.improve_multipliers``); ``solver``: the conic solver;
    ``termination.time_limit``: seconds for the whole relaxation, setup included (the
    solver gets what is left; the bound stays valid at whatever multipliers it reached,
    docs section 4)."""

    n_levels: int = setting(600, Range(lo=2, hi=100_000, integer=True), scales="tasks")
    n_channel_cuts: int = setting(128, Range(lo=2, hi=10_000, integer=True), scales="tasks")
    n_conic_cuts: int = setting(8, Range(lo=1, hi=10_000, integer=True), scales="tasks")
    improve: bool = setting(True)
    solver: str = setting(DEFAULT_SOLVER, rules=(
        Rule(f"{DEFAULT_SOLVER} or another installed cvxpy solver of second-order cones",
             lambda s: str(s.solver).upper() in conic_solvers(),
             detail=lambda: "installed: " + ", ".join(conic_solvers())),))
    termination: Termination = setting(Termination(), uses=TIMED)


@dataclass(frozen=True, kw_only=True, eq=False)
class Relaxation:
    """What the relaxation yields: the certified bound with its multipliers, the solver's
    objective and status, and the pieces it was built from."""

    bound: percell.LagrangeBound
    solver_objective: float | None
    solver_status: str
    per_task: percell.PerTask
    cuts: percell.Cuts


def epigraph_caps(scenario: Scenario, lp: program.LinearProgram, cu: percell.Cuts, rows: np.ndarray) -> np.ndarray:
    """``lp.ub`` with finite caps on the epigraph variables that no optimum reaches beyond:
    for the program's tasks ``rows``: ``t_i <= max_s b_is`` (the lines at ``C >= C_min``, ``o <= 1``), ``u1 = x^2/F <= 1/f_min``
    and ``u2 = F^2/x <= f_max^2`` (``f_min x <= F <= f_max x``, GHz). Finite, well-scaled
    boxes keep Clarabel's iterates on the problem's scale."""
    p = scenario.params
    ub = lp.ub.copy()
    ub[lp.col(program.TT)] = np.max(cu.b[rows], axis=1)
    ub[lp.col(program.U1)] = 1e9 / p.f_uav_min
    ub[lp.col(program.U2)] = (p.f_uav_max / 1e9) ** 2
    return ub


def relaxation(scenario: Scenario, link, settings: RelaxSettings | None = None, *, method: str = "relax") -> Relaxation:
    """Build and solve the relaxation at ``link``'s position; certify by weak duality.
    Under a time limit, a set-up that cannot fit it is refused up front (``fits``; the
    error names ``method``)."""
    settings = settings or RelaxSettings()
    time_limit = settings.termination.time_limit
    clock = Stopwatch()
    deadline = Deadline(time_limit)
    import cvxpy as cp  # here, not at the top: a second of import that only a relaxation needs

    fits.refuse_unless_fits(method, scenario, time_limit, clock.elapsed(), lambda sub: _setup(sub, link, settings),
                            f"per-task staircases of {settings.n_levels} levels, their cuts and the program")
    pt = percell.per_task(scenario, link, settings.n_levels)
    cu = percell.cuts(scenario, pt, settings.n_channel_cuts)
    U = pt.n_uav
    rows = np.flatnonzero(pt.can)  # the pairs that can offload; a task in none stays on its MD
    covered = np.zeros(scenario.n_tasks, dtype=bool)
    covered[pt.task[rows]] = True
    fixed = float(np.sum(pt.md[~covered]))
    if not len(rows):
        return Relaxation(bound=percell.lagrangian(scenario, pt, 0.0, 0.0), solver_objective=fixed,
                          solver_status="optimal", per_task=pt, cuts=cu)
    conic = percell.thinned(cu, settings.n_conic_cuts)
    lp = program.build(scenario, pt, conic, uav_tangents=False, tasks=rows)
    z = cp.Variable(len(rows) * program.NV, nonneg=True)
    fin_lo, fin_hi = np.isfinite(lp.lo), np.isfinite(lp.hi)
    eq = fin_lo & fin_hi & (lp.lo == lp.hi)
    upper = fin_hi & ~eq
    budgets = np.zeros(len(lp.hi), dtype=bool)
    budgets[-2 * U:] = True
    col = lp.col
    xu, F, u1, u2 = z[col(program.XU)], z[col(program.FF)], z[col(program.U1)], z[col(program.U2)]
    lower = fin_lo & ~eq
    budget_rows = cp.Constant(lp.A[budgets]) @ z <= lp.hi[budgets]
    cons = [
        lp.A[eq] @ z == lp.lo[eq],
        lp.A[lower] @ z >= lp.lo[lower],
        lp.A[upper & ~budgets] @ z <= lp.hi[upper & ~budgets],
        budget_rows,
        z <= epigraph_caps(scenario, lp, conic, rows),
        cp.SOC(u1 + F, cp.vstack([2 * xu, u1 - F]), axis=0),   # u1 >= x_UAV^2 / F
        cp.SOC(u2 + xu, cp.vstack([2 * F, u2 - xu]), axis=0),  # u2 >= F^2 / x_UAV
    ]
    prob = cp.Problem(cp.Minimize(lp.cost @ z), cons)
    left = deadline.remaining()
    if deadline.expired():
        status = TIME_LIMIT
    else:
        try:
            prob.solve(solver=settings.solver, verbose=solver_output(log), **({} if left is None else {"time_limit": left}))
            status = prob.status
        except cp.error.SolverError as exc:
            status = f"solver_error: {exc}"
        if deadline.expired() and status not in (cp.OPTIMAL,):
            status = TIME_LIMIT
    log.debug("relaxation of %d tasks: %s status %s after %.3g s", scenario.n_tasks, settings.solver, status, clock.elapsed())
    ok = status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
    dual = budget_rows.dual_value
    duals = np.nan_to_num(np.asarray(dual, dtype=float).reshape(-1)) if dual is not None else np.zeros(2 * U)
    solver_prices = (percell.reported_prices(np.maximum(duals[:U], 0.0)),
                     percell.reported_prices(np.maximum(duals[U:] / 1e9, 0.0)))
    prices = [solver_prices] if ok else [solver_prices, (0.0, 0.0)]  # any prices >= 0 give a valid bound
    if settings.improve and not deadline.expired():
        prices = [percell.improve_multipliers(scenario, pt, *prices[-1], deadline=deadline)]
    bound = max((percell.lagrangian(scenario, pt, lam, mu) for lam, mu in prices), key=lambda b: b.value)
    return Relaxation(bound=bound, solver_objective=float(prob.value) + fixed if ok else None, solver_status=str(status),
                      per_task=pt, cuts=cu)


def _setup(scenario: Scenario, link, settings: RelaxSettings) -> None:
    """The relaxation's set-up before its solver (what ``fits`` times on a sample)."""
    pt = percell.per_task(scenario, link, settings.n_levels)
    cu = percell.cuts(scenario, pt, settings.n_channel_cuts)
    program.build(scenario, pt, percell.thinned(cu, settings.n_conic_cuts), uav_tangents=False, tasks=np.flatnonzero(pt.can))


def solve(scenario: Scenario, *, at=None, settings: RelaxSettings | None = None, rng=None, callback=None) -> SolveResult:
    """The certified lower bound at UAV position ``at`` (status ``bound``; no decision).

    The bound is the weak-duality value at the solver's multipliers improved by the dual
    search, valid for any of them (module doc): when Clarabel fails (as it can at eps = 0)
    the search starts from zero multipliers, still proven, so the status stays ``bound`` and
    ``info["solver_status"]`` says what happened; ``time_limit`` when the time limit cut the
    relaxation.
    """
    clock = Stopwatch()
    link = links(scenario, at)
    rel = relaxation(scenario, link, settings)
    lb = rel.bound.value
    if callback is not None:
        callback(IterationRecord(iteration=1, best_objective=lb, n_evaluations=0, elapsed_s=clock.elapsed()))
    status = "time_limit" if rel.solver_status == TIME_LIMIT else "bound" if np.isfinite(lb) else "error"
    return SolveResult(
        method="relax", status=status, objective=None, lower_bound=lb,
        iterations=1, history=(lb,), solve_time_s=clock.elapsed(), at=link.at,
        info={"solver_status": rel.solver_status, "solver_objective": rel.solver_objective,
              "lam": rel.bound.lam, "mu": rel.bound.mu},
    )
