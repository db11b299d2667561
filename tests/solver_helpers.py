"""Tiny named cvxpy problems whose optimum is known independently (by hand or by
enumeration), to be solved by every installed solver that accepts them.

They check the solver stack the formulations rely on (Clarabel for the relaxation, HiGHS
and SCIP for mixed-integer programs) before any bound is trusted.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Callable

import cvxpy as cp
import numpy as np


@dataclass(frozen=True)
class KnownProblem:
    """``build()`` returns a fresh cvxpy problem; ``optimum`` its known optimal value."""

    name: str
    build: Callable[[], cp.Problem]
    optimum: float
    cones: frozenset
    rel_tol: float = 1e-5


def _lp() -> cp.Problem:
    """min x + y s.t. x + 2y >= 2, 3x + y >= 3, x, y >= 0: vertex (0.8, 0.6), value 1.4."""
    x = cp.Variable(2, nonneg=True)
    return cp.Problem(cp.Minimize(cp.sum(x)), [x[0] + 2 * x[1] >= 2, 3 * x[0] + x[1] >= 3])


def _perspective() -> cp.Problem:
    """min 1/F + F^2 over F in [0.1, 10] via quad_over_lin: F* = 2^(-1/3), value 1.5 * 2^(1/3)."""
    F = cp.Variable()
    return cp.Problem(cp.Minimize(cp.quad_over_lin(1, F) + cp.square(F)), [F >= 0.1, F <= 10])


def _rate() -> cp.Problem:
    """min 1 / (C log(1 + a/C)) over C in [0.5, 2], a = 3: decreasing in C, so C = 2."""
    C = cp.Variable()
    r = -cp.rel_entr(C, C + 3.0)
    return cp.Problem(cp.Minimize(cp.inv_pos(r)), [C >= 0.5, C <= 2])


_KNAP_V, _KNAP_W, _KNAP_CAP = np.array([5.0, 4.0, 3.0, 7.0]), np.array([[2, 3, 1, 4], [4, 1, 2, 3]]), np.array([6, 7])


def _milp() -> cp.Problem:
    """A two-constraint 0/1 knapsack (maximize value)."""
    z = cp.Variable(4, boolean=True)
    return cp.Problem(cp.Maximize(_KNAP_V @ z), [_KNAP_W @ z <= _KNAP_CAP])


def _knapsack_by_enumeration() -> float:
    best = -np.inf
    for z in itertools.product((0, 1), repeat=4):
        z = np.array(z)
        if np.all(_KNAP_W @ z <= _KNAP_CAP):
            best = max(best, float(_KNAP_V @ z))
    return best


def _misocp() -> cp.Problem:
    """min sum_i (x_i^2 / F_i) - 2 x_i with F_i <= x_i, sum F <= 1.5, x binary: two items on
    at F = 0.75 give 2 * (1/0.75 - 2) = -4/3; one item gives 1 - 2 = -1; none gives 0."""
    x = cp.Variable(3, boolean=True)
    F = cp.Variable(3, nonneg=True)
    t = cp.Variable(3)
    cons = [F <= x, cp.sum(F) <= 1.5, cp.SOC(t + F, cp.vstack([2 * x, t - F]), axis=0)]
    return cp.Problem(cp.Minimize(cp.sum(t) - 2 * cp.sum(x)), cons)


_LIN = frozenset({"Zero", "NonNeg"})

PROBLEMS = {
    "continuous": [
        KnownProblem("lp", _lp, 1.4, _LIN),
        KnownProblem("perspective", _perspective, 1.5 * 2 ** (1 / 3), _LIN | {"SOC"}),
        KnownProblem("rate", _rate, 1.0 / (2.0 * np.log(1.0 + 3.0 / 2.0)), _LIN | {"SOC", "ExpCone"}),
    ],
    "mixed_integer": [
        KnownProblem("knapsack", _milp, _knapsack_by_enumeration(), _LIN),
        KnownProblem("misocp", _misocp, -4.0 / 3.0, _LIN | {"SOC"}, rel_tol=1e-4),
    ],
}


def applicable_solvers(known: KnownProblem, mixed_integer: bool) -> list[str]:
    """Installed cvxpy solvers whose supported cones (mixed-integer cones for MI problems)
    cover the problem's cones."""
    from cvxpy.reductions.solvers import defines

    out = []
    for name in cp.installed_solvers():
        solver = defines.SOLVER_MAP_CONIC.get(name) or defines.SOLVER_MAP_QP.get(name)
        if solver is None or (mixed_integer and not solver.MIP_CAPABLE):
            continue
        supported = solver.MI_SUPPORTED_CONSTRAINTS if mixed_integer else solver.SUPPORTED_CONSTRAINTS
        if known.cones <= {c.__name__ for c in supported}:
            out.append(name)
    return out


def solve_with(problem: cp.Problem, solver: str) -> tuple[str, float | None]:
    """Status and value of ``problem`` solved by ``solver`` (quietly)."""
    try:
        problem.solve(solver=solver)
    except cp.error.SolverError as exc:
        return f"solver_error: {exc}", None
    return problem.status, problem.value
