"""What every assignment heuristic shares: allowed sites, random feasible decisions, and
the repair that maps any candidate into the feasible set (docs/model.md sections 3-5, 8).

All functions work on populations (leading axis P) so heuristics stay vectorized.
"""

from __future__ import annotations

import numpy as np

from formulations.core.jit import njit
from formulations.core.model import (DC, MD, UAV, Decision, Links, Scenario, as_rows, fleet_sites, lead_rows, pairwise_sum,
                                     per_params, read_only, site_masks, zero_uavs)


def allowed_sites(scenario: Scenario, link: Links) -> np.ndarray:
    """(n, 2U + 1) bool over the sites ``k`` of ``model.fleet_sites``: MD always; UAV u and
    the DC via u where UAV u's link lets the task's MD offload (docs/model.md sections 3, 11;
    one UAV: (n, 3), MD, UAV, DC)."""
    can = link.can_rows[:, scenario.task_md].T  # (n, U)
    allowed = np.ones((scenario.n_tasks, 2 * can.shape[1] + 1), dtype=bool)
    allowed[:, 1::2], allowed[:, 2::2] = can, can
    return allowed


def all_local(scenario: Scenario) -> Decision:
    """Every task on its MD at the MD's highest frequency: feasible whatever the links and
    budgets (docs/model.md section 3), the answer a method cut by its time limit before
    its first population falls back to."""
    n, K, p = scenario.n_tasks, scenario.K, scenario.params
    return Decision(site=np.full(n, MD), channels=np.zeros(n), p_md=np.full(K, p.p_md_min), f_md=np.full(K, p.f_md_max),
                    p_uav=np.zeros(n), f_uav=np.zeros(n))


def max_uav_tasks(scenario: Scenario) -> int:
    """``floor(F_U / f_uav_min)``: more tasks on one UAV cannot meet its ``sum f^U <= F_U``."""
    p = scenario.params
    return int(np.floor(p.F_U / p.f_uav_min * (1 + 1e-12)))


def max_offloaded_tasks(scenario: Scenario) -> int:
    """``floor(N_c / C_min)``: more tasks offloaded through one UAV cannot meet its ``sum C <= N_c``."""
    p = scenario.params
    return int(np.floor(p.N_c / p.C_min * (1 + 1e-12)))


def scale_into_budget(values: np.ndarray, used: np.ndarray, lower: float, budget: float) -> np.ndarray:
    """Shrink the used entries of each row toward ``lower`` until their sum is ``budget``.

    ``v' = lower + (v - lower) (budget - m lower) / (sum v - m lower)`` for rows whose used
    sum exceeds the budget (m used entries, all >= lower, ``m lower <= budget``); other rows
    are returned unchanged. Order and bounds are preserved. Compiled (``_budget_factor``);
    the floats are numpy's (``sum v`` in numpy's pairwise order).
    """
    values = np.asarray(values, dtype=float)
    shape = np.broadcast_shapes(values.shape, np.shape(used))
    v, u = (as_rows(np.broadcast_to(a, shape)) for a in (values, np.asarray(used, dtype=bool)))
    return _scaled_rows(v, u, float(lower), float(budget)).reshape(shape)


@njit(cache=True)
def _scaled_rows(v, used, lower, budget):  # pragma: no cover - compiled
    """``scale_into_budget`` on rows (R, n)."""
    out = v.copy()
    for r in range(v.shape[0]):
        factor = _budget_factor(v[r], used[r], lower, budget)
        for i in range(v.shape[1]):
            if used[r, i]:
                out[r, i] = lower + (v[r, i] - lower) * factor
    return out


@njit(cache=True, error_model="numpy")
def _budget_factor(v, used, lower, budget):  # pragma: no cover - compiled
    """The factor of ``scale_into_budget`` for one row: ``(budget - m lower) / (sum v - m
    lower)`` when the used sum exceeds the budget, else 1; nan -> 1, clipped to [0, 1]. A
    zero denominator (every used entry at ``lower``, ``m lower > budget``) divides as numpy
    does (-inf, so 0)."""
    masked = np.where(used, v, 0.0)
    m = float(np.sum(used))
    total = 0.0 + pairwise_sum(masked, 0, len(masked))
    factor = (budget - m * lower) / (total - m * lower) if total > budget else 1.0
    if np.isnan(factor):
        return 1.0
    return min(max(factor, 0.0), 1.0)


def excess_tasks(mask: np.ndarray, cap: int, rng: np.random.Generator, group=None, n_groups: int = 1) -> np.ndarray:
    """A random choice of the tasks in ``mask`` beyond the first ``cap`` of each row and
    ``group`` (each task's UAV, (..., n) integers in ``[0, n_groups)``; None: one group):
    keys ``rng.random`` on the masked tasks (drawn only when some row has a group of more than
    ``cap``), each task's rank in the ``argsort`` of its row's keys within its group, the
    masked tasks of rank ``>= cap``.

    Compiled (``_excess_rows``): the masked tasks of a row's group in the stable order of
    their keys (the others' keys are inf, so they come after them), which is ``argsort``'s
    whenever the masked keys of a group are distinct; with two equal keys (where
    ``argsort``'s order is its own) the ranks are numpy's expression's."""
    mask = np.asarray(mask, dtype=bool)
    out = _excess(mask, cap, rng, group, n_groups)
    return np.zeros_like(mask) if out is None else out


def _excess(mask: np.ndarray, cap: int, rng: np.random.Generator, group, n_groups: int) -> np.ndarray | None:
    """``excess_tasks`` of a bool ``mask``, None when no group of a row has more than ``cap``
    (nothing drawn, nothing to move: ``repair`` then keeps its sites as they are)."""
    rows = as_rows(mask)
    groups = as_rows(zero_uavs(mask.shape) if group is None else np.broadcast_to(group, mask.shape))
    if _most_per_group(rows, groups, n_groups) <= cap:
        return None
    keys = rng.random(mask.shape)
    out, tied = _excess_rows(rows, read_only(np.ascontiguousarray(keys).reshape(rows.shape)), groups, int(cap), n_groups)
    return _ranked_excess(mask, keys, cap, groups.reshape(mask.shape), n_groups) if tied else out.reshape(mask.shape)


def _ranked_excess(mask: np.ndarray, keys: np.ndarray, cap: int, group: np.ndarray, n_groups: int) -> np.ndarray:
    """``excess_tasks`` by numpy's ``argsort`` of each group's masked keys."""
    mine = mask[..., None, :] & (group[..., None, :] == np.arange(n_groups)[:, None])
    rank = np.argsort(np.argsort(np.where(mine, keys[..., None, :], np.inf), axis=-1), axis=-1)
    return np.any(mine & (rank >= cap), axis=-2)


@njit(cache=True)
def _most_per_group(mask, group, n_groups):  # pragma: no cover - compiled
    """The largest number of True entries of one group in a row of ``mask`` (R, n)."""
    most = 0
    count = np.zeros(n_groups, np.int64)
    for r in range(mask.shape[0]):
        count[:] = 0
        for i in range(mask.shape[1]):
            if mask[r, i]:
                count[group[r, i]] += 1
        most = max(most, count.max())
    return most


@njit(cache=True)
def _excess_rows(mask, keys, group, cap, n_groups):  # pragma: no cover - compiled
    """``excess_tasks`` on rows (R, n), and whether some group of a row has two equal masked keys."""
    R, n = mask.shape
    out = np.zeros((R, n), dtype=np.bool_)
    index, values = np.empty(n, np.int64), np.empty(n)
    for r in range(R):
        for g in range(n_groups):
            m = 0
            for i in range(n):
                if mask[r, i] and group[r, i] == g:
                    index[m], values[m] = i, keys[r, i]
                    m += 1
            if m <= cap:
                continue
            order = np.argsort(values[:m], kind="mergesort")
            for k in range(m):
                if k > 0 and values[order[k]] == values[order[k - 1]]:
                    return out, True
                if k >= cap:
                    out[r, index[order[k]]] = True
    return out, False


def repair(scenario: Scenario, link: Links, decision: Decision, rng: np.random.Generator) -> Decision:
    """Map a population of candidates (integer sites) into the feasible set, UAV by UAV
    (docs/model.md sections 8, 11).

    1. Sites out of {MD, UAV, DC} and UAVs out of the fleet are clipped; tasks whose MD
    cannot offload to their UAV become MD. 2. At most ``max_uav_tasks`` tasks on each UAV
    per row: random excess UAV tasks go to the DC via the same UAV. 3. At most
    ``max_offloaded_tasks`` tasks offloaded through each UAV: random excess go to MD.
    4. Continuous variables are clipped into their bounds. 5. Channels and UAV frequencies
    are scaled into each UAV's budgets (``scale_into_budget``). 6. Entries the chosen sites
    do not use are set to 0 (docs/interface.md convention), a local task's UAV too.
    """
    U = scenario.n_uav
    if U > 1:
        uav = np.clip(decision.uav, 0, U - 1)
        can, group = link.can_rows[uav, scenario.task_md], uav
    else:  # one UAV: every task's UAV is 0 (the shared zeros), one group, the same ranks without the group arrays
        uav, can, group = zero_uavs(decision.uav.shape), link.can_rows[0][scenario.task_md], None
    site = np.where(can, np.clip(np.asarray(decision.site, dtype=np.int64), MD, DC), MD)
    move = _excess(site == UAV, max_uav_tasks(scenario), rng, group, U)
    if move is not None:
        site = np.where(move, DC, site)
    move = _excess(site != MD, max_offloaded_tasks(scenario), rng, group, U)
    if move is not None:
        site = np.where(move, MD, site)
    return _site_normalized(scenario, decision, site, clip=True, uav=uav)


def decision_at_sites(k: np.ndarray, values: dict) -> Decision:
    """A decision (population) at the ``2U + 1`` sites ``k`` (``model.fleet_sites``) with the
    continuous ``values`` (channels, ``p_md``, ``f_md``, ``p_uav``, ``f_uav``)."""
    site, uav = fleet_sites(k)
    return Decision(site=site, uav=uav, **values)


def clipped(scenario: Scenario, decision: Decision, site: np.ndarray) -> Decision:
    """``decision`` with sites ``site`` and every continuous variable clipped into its bounds
    (``np.clip``'s floats: nan stays nan)."""
    p = scenario.params
    return Decision(
        site=site,
        uav=decision.uav,
        channels=_clip(decision.channels, p.C_min, p.C_max),
        p_md=_clip(decision.p_md, p.p_md_min, p.p_md_max),
        f_md=_clip(decision.f_md, p.f_md_min, p.f_md_max),
        p_uav=_clip(decision.p_uav, p.p_uav_min, p.p_uav_max),
        f_uav=_clip(decision.f_uav, p.f_uav_min, p.f_uav_max),
    )


def _clip(v, lo: float, hi: float) -> np.ndarray:
    """``np.clip(v, lo, hi)`` for float arrays, compiled (a kernel call instead of numpy's
    wrapper): all entries as one row of ``_clipped_copy``."""
    v = np.asarray(v, dtype=float)
    return _clipped_copy(read_only(np.ascontiguousarray(v).reshape(1, -1)), float(lo), float(hi), True).reshape(v.shape)


def normalize(scenario: Scenario, decision: Decision) -> Decision:
    """Scale channels and UAV frequencies into each UAV's budgets and zero unused entries.

    Works for integer sites and fractions alike: an entry is used when the share of the
    task that needs it is positive (docs/model.md section 5, ``partial``). One compiled pass
    per decision (``_normalized_rows``), the floats of ``scale_into_budget``.
    """
    if not decision.partial:
        return _site_normalized(scenario, decision, decision.site, clip=False)
    masks = site_masks(decision)
    lead = np.broadcast_shapes(*(m.shape[:-1] for m in masks), *(getattr(decision, name).shape[:-1] for name in
                                                                     ("channels", "p_md", "f_md", "p_uav", "f_uav", "uav")))
    rows = [lead_rows(a, lead) for a in
            (*masks, decision.channels, decision.p_md, decision.f_md, decision.p_uav, decision.f_uav, decision.uav)]
    out = _normalized_rows(*rows, read_only(scenario.task_md), scenario.K, scenario.n_uav, _repair_constants(scenario.params))
    channels, p_md, f_md, p_uav, f_uav, uav = (v.reshape(lead + v.shape[-1:]) for v in out)
    return Decision(site=decision.site, uav=uav, channels=channels, p_md=p_md, f_md=f_md, p_uav=p_uav, f_uav=f_uav)


def _site_normalized(scenario: Scenario, decision: Decision, site: np.ndarray, *, clip: bool,
                     uav: np.ndarray | None = None) -> Decision:
    """``normalize`` of ``decision`` with integer sites ``site`` and UAVs ``uav`` (None: its
    own), its continuous variables first clipped into their bounds if ``clip``
    (``normalize(clipped(...))``, the same floats), in one compiled pass
    (``_site_normalized_rows``)."""
    values = (decision.channels, decision.p_md, decision.f_md, decision.p_uav, decision.f_uav,
              decision.uav if uav is None else uav)
    lead = site.shape[:-1]
    if any(v.shape[:-1] != lead for v in values):
        lead = np.broadcast_shapes(lead, *(v.shape[:-1] for v in values))
    rows = [lead_rows(a, lead) for a in (site, *values)]
    out = _site_normalized_rows(*rows, read_only(scenario.task_md), scenario.K, scenario.n_uav,
                                _repair_constants(scenario.params), clip)
    channels, p_md, f_md, p_uav, f_uav, uav = (v.reshape(lead + v.shape[-1:]) for v in out)
    return Decision(site=site, uav=uav, channels=channels, p_md=p_md, f_md=f_md, p_uav=p_uav, f_uav=f_uav)


@per_params
def _repair_constants(p) -> np.ndarray:
    """The bounds of ``clipped`` (channels, ``p_md``, ``f_md``, ``p_uav``, ``f_uav``: lo, hi)
    and ``normalize``'s ``C_min, N_c, f_uav_min, F_U`` of one parameter set (read-only)."""
    b = np.array([p.C_min, p.C_max, p.p_md_min, p.p_md_max, p.f_md_min, p.f_md_max, p.p_uav_min, p.p_uav_max,
                  p.f_uav_min, p.f_uav_max, p.C_min, p.N_c, p.f_uav_min, p.F_U], dtype=float)
    b.setflags(write=False)
    return b


@njit(cache=True)
def _site_normalized_rows(site, channels, p_md, f_md, p_uav, f_uav, uav, task_md, K, U, b,
                          clip):  # pragma: no cover - compiled
    """``_site_normalized`` on rows (R, n | K): the site masks (offloaded: UAV or DC, on the
    UAV, local), the five arrays clipped (``_clipped_copy``) or copied, then
    ``_normalized_rows``; ``b`` from ``_repair_constants``."""
    R, n = site.shape
    offloaded, on_uav, local = np.empty((R, n), np.bool_), np.empty((R, n), np.bool_), np.empty((R, n), np.bool_)
    for r in range(R):
        for i in range(n):
            s = site[r, i]
            offloaded[r, i], on_uav[r, i], local[r, i] = s == UAV or s == DC, s == UAV, s == MD
    return _normalized_rows(offloaded, on_uav, local, _clipped_copy(channels, b[0], b[1], clip),
                            _clipped_copy(p_md, b[2], b[3], clip), _clipped_copy(f_md, b[4], b[5], clip),
                            _clipped_copy(p_uav, b[6], b[7], clip), _clipped_copy(f_uav, b[8], b[9], clip), uav, task_md, K,
                            U, b)


@njit(cache=True)
def _clipped_copy(v, lo, hi, clip):  # pragma: no cover - compiled
    """A copy of the rows ``v``, clipped into ``[lo, hi]`` as ``np.clip`` does (nan stays) if ``clip``."""
    out = np.empty(v.shape)
    for r in range(v.shape[0]):
        for i in range(v.shape[1]):
            x = v[r, i]
            out[r, i] = (lo if x < lo else (hi if x > hi else x)) if clip else x
    return out


@njit(cache=True)
def _normalized_rows(offloaded, on_uav, local, channels, p_md, f_md, p_uav, f_uav, uav, task_md, K, U,
                     b):  # pragma: no cover - compiled
    """``normalize`` on rows (R, n | K): ``p_md`` where an MD uploads a task, ``f_md`` where
    it computes one, channels, ``p_uav`` and the UAV where offloaded, ``f_uav`` where on the
    UAV (the two scaled into each UAV's budgets, ``C_min, N_c, f_uav_min, F_U`` = ``b[10:14]``),
    0 elsewhere. A task whose UAV is not in ``[0, U)`` keeps it and counts in no budget."""
    C_min, N_c, f_min, F_U = b[10], b[11], b[12], b[13]
    R, n = offloaded.shape
    C_out, pu_out, fu_out = np.zeros((R, n)), np.zeros((R, n)), np.zeros((R, n))
    pm_out, fm_out = np.zeros((R, K)), np.zeros((R, K))
    uav_out = np.zeros((R, n), np.int64)
    fc, ff = np.empty(U), np.empty(U)
    mine_C, mine_f = np.empty(n, np.bool_), np.empty(n, np.bool_)
    for r in range(R):
        for u in range(U):
            for i in range(n):
                mine_C[i] = offloaded[r, i] and uav[r, i] == u
                mine_f[i] = on_uav[r, i] and uav[r, i] == u
            fc[u] = _budget_factor(channels[r], mine_C, C_min, N_c)
            ff[u] = _budget_factor(f_uav[r], mine_f, f_min, F_U)
        for i in range(n):
            j = task_md[i]
            u = uav[r, i]
            inside = 0 <= u < U
            if offloaded[r, i]:
                C_out[r, i] = C_min + (channels[r, i] - C_min) * fc[u] if inside else channels[r, i]
                pu_out[r, i] = p_uav[r, i]
                pm_out[r, j] = p_md[r, j]
                uav_out[r, i] = u
            if on_uav[r, i]:
                fu_out[r, i] = f_min + (f_uav[r, i] - f_min) * ff[u] if inside else f_uav[r, i]
            if local[r, i]:
                fm_out[r, j] = f_md[r, j]
    return C_out, pm_out, fm_out, pu_out, fu_out, uav_out


def uniform_continuous(scenario: Scenario, rng: np.random.Generator, size: int) -> dict:
    """Channels, powers and frequencies drawn uniformly within their bounds (docs/model.md section 8)."""
    p = scenario.params
    n, K = scenario.n_tasks, scenario.K
    return {
        "channels": rng.uniform(p.C_min, p.C_max, (size, n)),
        "p_md": rng.uniform(p.p_md_min, p.p_md_max, (size, K)),
        "f_md": rng.uniform(p.f_md_min, p.f_md_max, (size, K)),
        "p_uav": rng.uniform(p.p_uav_min, p.p_uav_max, (size, n)),
        "f_uav": rng.uniform(p.f_uav_min, p.f_uav_max, (size, n)),
    }


def random_sites(scenario: Scenario, link: Links, rng: np.random.Generator, size: int) -> np.ndarray:
    """(size, n) sites uniform among the ``2U + 1`` sites the links allow (``model.fleet_sites``;
    one UAV: MD, UAV, DC)."""
    allowed = allowed_sites(scenario, link).astype(float)
    u = rng.random((size, scenario.n_tasks))
    cdf = np.cumsum(allowed / allowed.sum(axis=-1, keepdims=True), axis=-1)
    return np.minimum((u[..., None] >= cdf[None]).sum(axis=-1), allowed.shape[-1] - 1).astype(np.int64)


def random_decisions(scenario: Scenario, link: Links, rng: np.random.Generator, size: int) -> Decision:
    """``size`` random feasible decisions (the RAN method of docs/model.md section 8, repaired)."""
    sites = random_sites(scenario, link, rng, size)
    return repair(scenario, link, decision_at_sites(sites, uniform_continuous(scenario, rng, size)), rng)
