"""The linear part shared by ``relax`` (with conic UAV terms) and ``exact`` (with tangents).

Variables per block, in this order (8 per block; channels, GHz, seconds):
``x_MD, x_UAV, x_DC, C, t, F, u1, u2``. A block is one of ``PerTask``'s (task, UAV) pairs
(one UAV: a task); ``x_MD`` lives in the first block of its task (bound 0 in the others).
Rows (docs/formulations.md, sections 3-5 and 9):

- per task ``x_MD + sum over its blocks (x_UAV + x_DC) = 1``; ``x_UAV, x_DC <= can`` of the
  pair (variable bounds);
- per block ``C_min o <= C <= l_{m-1} o`` with ``o = x_UAV + x_DC``; ``t >= b_s o - slope_s C``;
- ``f_min x_UAV <= F <= f_max x_UAV``;
- with ``uav_tangents``: ``u1 >= (h(f0) - f0 h'(f0)) x_UAV + h'(f0) F`` (cost 1, u2 unused);
  without: u1, u2 are the epigraphs of ``x_UAV^2/F`` and ``F^2/x_UAV`` (cones added by the
  caller; costs ``c`` and ``eps kappa_U' c``);
- the budgets are the LAST ``2U`` rows: ``sum C <= N_c`` over each UAV's blocks (u = 0 ..
  U - 1), then ``sum F <= F_U`` over each UAV's blocks (one UAV: the last two rows).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from formulations.core.model import Scenario
from formulations.assignment.percell import Cuts, PerTask

if TYPE_CHECKING:
    import scipy.sparse as sp

NV = 8
XM, XU, XD, CC, TT, FF, U1, U2 = range(NV)


@dataclass(frozen=True, eq=False)
class LinearProgram:
    """``lo <= A z <= hi``, ``0 <= z <= ub``, cost ``cost @ z``; the budgets are the last
    ``2U`` rows (channels of UAV 0 .. U - 1, then CPU); block j is pair ``pairs[j]``."""

    A: sp.csr_matrix
    lo: np.ndarray
    hi: np.ndarray
    ub: np.ndarray
    cost: np.ndarray
    n: int
    pairs: np.ndarray

    def col(self, k: int) -> np.ndarray:
        return np.arange(self.n) * NV + k


def blocks(pt: PerTask) -> np.ndarray:
    """The pairs a whole-batch program needs: every task's UAV-0 pair (it carries ``x_MD``)
    and every pair that can offload (one UAV: every task)."""
    return np.flatnonzero((pt.uav == 0) | pt.can)


def build(scenario: Scenario, pt: PerTask, cu: Cuts, *, uav_tangents: bool, tasks: np.ndarray | None = None) -> LinearProgram:
    """The rows, bounds and costs of the module doc, for the pairs ``tasks`` (default
    ``blocks(pt)``; variable block j of the program is pair ``tasks[j]``)."""
    p = scenario.params
    sel = blocks(pt) if tasks is None else np.asarray(tasks)
    n = len(sel)
    task_of = pt.task[sel]
    distinct, first = np.unique(task_of, return_index=True)
    rank = np.searchsorted(distinct, task_of)
    rows, cols, vals, lo, hi = [], [], [], [], []
    r = 0

    def add(task, entries, lower, upper):
        """One row per entry of ``task``; ``entries`` are (variable, coefficient array)."""
        nonlocal r
        m = len(task)
        for k, v in entries:
            rows.append(np.arange(r, r + m))
            cols.append(task * NV + k)
            vals.append(np.broadcast_to(np.asarray(v, dtype=float), (m,)))
        lo.append(np.broadcast_to(np.asarray(lower, dtype=float), (m,)))
        hi.append(np.broadcast_to(np.asarray(upper, dtype=float), (m,)))
        r += m

    tasks = np.arange(n)
    for k, part in ((XM, first), (XU, tasks), (XD, tasks)):
        rows.append(r + rank[part])
        cols.append(part * NV + k)
        vals.append(np.ones(len(part)))
    lo.append(np.ones(len(distinct)))
    hi.append(np.ones(len(distinct)))
    r += len(distinct)
    add(tasks, [(CC, 1), (XU, -p.C_min), (XD, -p.C_min)], 0, np.inf)
    add(tasks, [(CC, 1), (XU, -cu.C_hi), (XD, -cu.C_hi)], -np.inf, 0)
    ts = np.repeat(tasks, cu.slope.shape[1])
    b, s = cu.b[sel].reshape(-1), cu.slope[sel].reshape(-1)
    add(ts, [(TT, 1), (XU, -b), (XD, -b), (CC, s)], 0, np.inf)
    fmin, fmax, FU = p.f_uav_min / 1e9, p.f_uav_max / 1e9, p.F_U / 1e9
    add(tasks, [(FF, 1), (XU, -fmin)], 0, np.inf)
    add(tasks, [(FF, 1), (XU, -fmax)], -np.inf, 0)
    if uav_tangents:
        tt = np.repeat(tasks, len(cu.f0))
        icpt = (cu.tangent_value[sel] - cu.f0[None, :] * cu.tangent_slope[sel]).reshape(-1)
        add(tt, [(U1, 1), (XU, -icpt), (FF, -cu.tangent_slope[sel].reshape(-1))], 0, np.inf)
    uav_of = pt.uav[sel]
    for k, budget in ((CC, p.N_c), (FF, FU)):
        for u in range(pt.n_uav):
            mine = tasks[uav_of == u]
            rows.append(np.full(len(mine), r))
            cols.append(mine * NV + k)
            vals.append(np.ones(len(mine)))
            lo.append(np.array([-np.inf]))
            hi.append(np.array([budget]))
            r += 1
    import scipy.sparse as sp

    A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r, n * NV))
    lp = LinearProgram(A=A, lo=np.concatenate(lo), hi=np.concatenate(hi), ub=np.full(n * NV, np.inf),
                       cost=np.zeros(n * NV), n=n, pairs=sel)
    can = pt.can[sel].astype(float)
    lp.ub[lp.col(XM)] = 0.0
    lp.ub[lp.col(XM)[first]] = 1.0
    lp.ub[lp.col(XU)] = can
    lp.ub[lp.col(XD)] = can
    lp.ub[lp.col(CC)] = p.C_max
    lp.ub[lp.col(FF)] = fmax
    lp.cost[lp.col(XM)] = pt.md[task_of]
    lp.cost[lp.col(TT)] = 1.0
    lp.cost[lp.col(XD)] = pt.dc[task_of]
    cG = scenario.c[task_of] / 1e9
    if uav_tangents:
        lp.cost[lp.col(U1)] = 1.0
        lp.ub[lp.col(U2)] = 0.0
    else:
        lp.cost[lp.col(U1)] = cG
        lp.cost[lp.col(U2)] = p.eps * p.kappa_uav * 1e27 * cG
    return lp
