"""The closed-form batch cost field: one feasible decision, and the model's cost of it, at
every position a ``Stop-v0`` episode can stop at, in one vectorized pass (docs/envs.md
"Fast training").

The rule at a position q (the links are the model's at q):

1. Continuous variables fixed before the sites, the same at every position: maximal
   powers ``p_md_max``, ``p_uav_max``; each MD's frequency the per-cycle optimum of
   ``c/f + eps kappa c f^2`` (``formulations.assignment.percell``, independent of c);
   each task's UAV frequency its own optimum (``percell.uav_compute_min``); each task's
   channel share ``share_i = min(C_max, N_c w_i / sum_all w)``, ``w = sqrt(s + o)``, so
   that any set of offloaded tasks fits the channel budget.
2. With these values every task's cost is separable: its cost at MD, UAV and DC at q (the
   model's per-task costs, ``model.task_costs``, for all positions at once); UAV and DC
   only where the link allows offloading and ``share_i >= C_min``.
3. Sites: the tasks whose UAV cost undercuts their cheaper other site go to the UAV in
   decreasing order of that saving, the longest prefix whose frequencies fit ``F_U``;
   every other task goes to the cheaper of MD and DC.
4. The channels are shared again among the tasks actually offloaded,
   ``C_i = min(C_max, N_c w_i / sum_offloaded w) >= share_i`` (more channels only lower an
   offloaded task's delay and energy at fixed powers), and the decision is normalized
   (``formulations.core.feasibility.normalize``: unused entries 0).
5. The model evaluates every position's decision at that position (``model.evaluate``,
   one call per set of positions with the same ``can_offload``); ``S(q)`` is its
   objective. Every decision is feasible by construction; one the model rejected would be
   replaced by the all-local decision (``fallbacks`` counts them; the tests expect 0).

So every value of the field is the model's cost of a real, complete, feasible decision
at that position: ``S(q) >= S*(q)``, and a stop's cost ``S(q) + eps T E_u`` is never below
the certified lower bound of the global stop point. The decision of a position follows
from its sites alone (``completed``), so the field keeps only ``S`` and the sites.

Fields are cached on disk (``formulations.core.cache``, sub-folder ``FOLDER``), keyed by
the scenario file's hash and ``RULE``, with the cache's digest of the arrays (``cache.put``,
``cache.get``): an entry whose arrays do not match its digest, or the scenario's shape, is
rebuilt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations.assignment import percell
from formulations.core import cache
from formulations.core.feasibility import all_local, normalize
from formulations.core.model import DC, MD, UAV, TOL, Decision, Links, Scenario, evaluate, link_table, task_costs, with_gains
from formulations.core.scenario import content_hash

#: The cache sub-folder of the fields, and the rule's version (part of every key).
FOLDER, RULE = "envs-fields", "closed_form-1"
#: The name of the method in ``info["assign"]``.
METHOD = "closed_form"


@dataclass(frozen=True, eq=False)
class CostField:
    """``S[k]`` and ``site[k]`` (n,) of the rule's decision at ``positions[k]``;
    ``fallbacks`` the positions where the all-local decision replaced it."""

    positions: np.ndarray
    S: np.ndarray
    site: np.ndarray
    fallbacks: int = 0


def fixed_values(scenario: Scenario) -> dict:
    """Step 1 of the module doc: powers, frequencies and the channel shares."""
    p = scenario.params
    _, f_md = percell._compute_min(1.0, p.kappa_md, p.eps, p.f_md_min, p.f_md_max)
    _, f_uav = percell.uav_compute_min(scenario)
    w = weights(scenario)
    share = np.minimum(p.C_max, p.N_c * w / max(float(np.sum(w)), 1e-300))
    return {"p_md": np.full(scenario.K, p.p_md_max), "f_md": np.full(scenario.K, float(f_md)),
            "p_uav": np.full(scenario.n_tasks, p.p_uav_max), "f_uav": np.asarray(f_uav, dtype=float), "channels": share}


def weights(scenario: Scenario) -> np.ndarray:
    return np.sqrt(scenario.s + scenario.o)


def row_link(table: tuple, positions: np.ndarray, k: int, can_offload=None) -> Links:
    """The ``Links`` of row k of ``model.link_table``'s (distance, gain, can_offload, los)."""
    distance, gain, can, los = table
    return Links(q=positions[k], distance=distance[k], gain=gain[k], can_offload=can[k] if can_offload is None else can_offload,
                 los=los[k])


def choose_sites(scenario: Scenario, positions: np.ndarray, table: tuple, values: dict) -> np.ndarray:
    """Steps 2-3 of the module doc at P positions (their ``model.link_table``; ``values``:
    ``fixed_values``): sites (P, n)."""
    p, n = scenario.params, scenario.n_tasks
    _, gain, can, _ = table
    uniform = Decision.stack([Decision(site=np.full(n, k), **values) for k in (MD, UAV, DC)])
    cost = task_costs(scenario, uniform, with_gains(row_link(table, positions, 0), gain[:, None, :]))[2]  # (P, 3, n)
    offload_ok = can[:, scenario.task_md] & (values["channels"] >= p.C_min)[None, :]
    md = cost[:, MD]
    uav = np.where(offload_ok, cost[:, UAV], np.inf)
    dc = np.where(offload_ok, cost[:, DC], np.inf)
    other = np.minimum(md, dc)
    with np.errstate(invalid="ignore"):
        saving = other - uav
    wants = saving > 0
    order = np.argsort(np.where(wants, -saving, np.inf), axis=1, kind="stable")
    f_sorted = np.take_along_axis(np.where(wants, values["f_uav"][None, :], 0.0), order, axis=1)
    fits = np.cumsum(f_sorted, axis=1) <= p.F_U * (1 + TOL)
    on_uav = np.zeros_like(wants)
    np.put_along_axis(on_uav, order, np.take_along_axis(wants, order, axis=1) & fits, axis=1)
    return np.where(on_uav, UAV, np.where(dc < md, DC, MD)).astype(np.int64)


def completed(scenario: Scenario, site: np.ndarray, values: dict | None = None) -> Decision:
    """Step 4 of the module doc: the decisions of sites (..., n), channels shared among the
    offloaded tasks, normalized; ``values``: ``fixed_values(scenario)`` when known."""
    p = scenario.params
    site = np.asarray(site, dtype=np.int64)
    values = fixed_values(scenario) if values is None else values
    off = site != MD
    w = np.where(off, weights(scenario), 0.0)
    total = np.sum(w, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        channels = np.where(off, np.minimum(p.C_max, p.N_c * w / total), 0.0)
    lead = site.shape[:-1]
    return normalize(scenario, Decision(
        site=site, channels=channels, p_md=np.broadcast_to(values["p_md"], lead + (scenario.K,)).copy(),
        f_md=np.broadcast_to(values["f_md"], lead + (scenario.K,)).copy(),
        p_uav=np.where(off, values["p_uav"], 0.0), f_uav=np.where(site == UAV, values["f_uav"], 0.0)))


def compute(scenario: Scenario, positions: np.ndarray) -> CostField:
    """The field at ``positions`` (P, 2), in one vectorized pass (module doc)."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 2)
    P, n = len(positions), scenario.n_tasks
    table = link_table(scenario, positions)
    _, gain, can, _ = table
    values = fixed_values(scenario)
    site = choose_sites(scenario, positions, table, values) if n else np.zeros((P, 0), dtype=np.int64)
    decisions = completed(scenario, site, values)
    S = np.empty(P)
    fallbacks = 0
    patterns, group = np.unique(can, axis=0, return_inverse=True)
    for g in range(len(patterns)):
        rows = np.flatnonzero(group.reshape(-1) == g)
        link = row_link(table, positions, rows[0], patterns[g])
        ev = evaluate(scenario, decisions[rows], link=with_gains(link, gain[rows]))
        S[rows] = np.where(ev.feasible, ev.objective, np.nan)
    bad = np.flatnonzero(~np.isfinite(S))
    if len(bad):
        local = all_local(scenario)
        for k in bad:
            S[k] = float(evaluate(scenario, local, at=positions[k]).objective)
            site[k] = MD
        fallbacks = len(bad)
    return CostField(positions=positions, S=S, site=site.astype(np.int8), fallbacks=fallbacks)


def cached(scenario: Scenario, positions: np.ndarray) -> CostField:
    """``compute``, read from the disk cache when a valid entry exists (module doc), else
    computed and stored."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 2)
    key = cache.content_key(RULE, content_hash(scenario), positions.tobytes())
    stored = cache.get(FOLDER, key, ("S", "site"))
    if stored is not None and shaped(stored, len(positions), scenario.n_tasks):
        return CostField(positions=positions, S=stored["S"], site=stored["site"])
    field = compute(scenario, positions)
    cache.put(FOLDER, key, {"S": field.S, "site": field.site})
    return field


def shaped(stored: dict, n_positions: int, n_tasks: int) -> bool:
    """Whether a stored entry (its digest already checked by ``cache.get``) has the expected
    shapes and dtypes."""
    S, site = stored["S"], stored["site"]
    return S.shape == (n_positions,) and site.shape == (n_positions, n_tasks) and S.dtype == np.float64 \
        and site.dtype == np.int8
