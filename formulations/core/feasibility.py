"""What every assignment heuristic shares: allowed sites, random feasible decisions, and
the repair that maps any candidate into the feasible set (docs/model.md sections 3-5, 8).

All functions work on populations (leading axis P) so heuristics stay vectorized.
"""

from __future__ import annotations

import numpy as np

from formulations.core.model import DC, MD, UAV, Decision, Links, Scenario, any_task_of_md, site_masks


def allowed_sites(scenario: Scenario, link: Links) -> np.ndarray:
    """(n, 3) bool: MD always; UAV and DC where the task's MD may offload (docs/model.md section 3)."""
    can = link.can_offload[scenario.task_md]
    return np.stack([np.ones_like(can), can, can], axis=-1)


def all_local(scenario: Scenario) -> Decision:
    """Every task on its MD at the MD's highest frequency: feasible whatever the links and
    budgets (docs/model.md section 3), the answer a method cut by its time limit before
    its first population falls back to."""
    n, K, p = scenario.n_tasks, scenario.K, scenario.params
    return Decision(site=np.full(n, MD), channels=np.zeros(n), p_md=np.full(K, p.p_md_min), f_md=np.full(K, p.f_md_max),
                    p_uav=np.zeros(n), f_uav=np.zeros(n))


def max_uav_tasks(scenario: Scenario) -> int:
    """``floor(F_U / f_uav_min)``: more UAV tasks cannot meet ``sum f^U <= F_U``."""
    p = scenario.params
    return int(np.floor(p.F_U / p.f_uav_min * (1 + 1e-12)))


def max_offloaded_tasks(scenario: Scenario) -> int:
    """``floor(N_c / C_min)``: more offloaded tasks cannot meet ``sum C <= N_c``."""
    p = scenario.params
    return int(np.floor(p.N_c / p.C_min * (1 + 1e-12)))


def scale_into_budget(values: np.ndarray, used: np.ndarray, lower: float, budget: float) -> np.ndarray:
    """Shrink the used entries of each row toward ``lower`` until their sum is ``budget``.

    ``v' = lower + (v - lower) (budget - m lower) / (sum v - m lower)`` for rows whose used
    sum exceeds the budget (m used entries, all >= lower, ``m lower <= budget``); other rows
    are returned unchanged. Order and bounds are preserved.
    """
    v = np.where(used, values, 0.0)
    m = used.sum(axis=-1, keepdims=True)
    total = v.sum(axis=-1, keepdims=True)
    slack = total - m * lower
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(total > budget, (budget - m * lower) / slack, 1.0)
    factor = np.clip(np.where(np.isnan(factor), 1.0, factor), 0.0, 1.0)  # +-inf clip to 1 and 0
    return np.where(used, lower + (values - lower) * factor, values)


def excess_tasks(mask: np.ndarray, cap: int, rng: np.random.Generator) -> np.ndarray:
    """A random choice of the tasks in ``mask`` beyond the first ``cap`` of each row."""
    if not np.any(mask.sum(axis=-1) > cap):
        return np.zeros_like(mask)
    keys = np.where(mask, rng.random(mask.shape), np.inf)
    rank = np.argsort(np.argsort(keys, axis=-1), axis=-1)
    return mask & (rank >= cap)


def repair(scenario: Scenario, link: Links, decision: Decision, rng: np.random.Generator) -> Decision:
    """Map a population of candidates (integer sites) into the feasible set.

    1. Sites out of {MD, UAV, DC} are clipped; tasks whose MD cannot offload become MD.
    2. At most ``max_uav_tasks`` UAV tasks per row: random excess UAV tasks go to the DC.
    3. At most ``max_offloaded_tasks`` offloaded tasks: random excess go to MD.
    4. Continuous variables are clipped into their bounds. 5. Channels and UAV
    frequencies are scaled into their budgets (``scale_into_budget``). 6. Entries the
    chosen sites do not use are set to 0 (docs/interface.md convention).
    """
    can = link.can_offload[scenario.task_md]
    site = np.where(can, np.clip(np.asarray(decision.site, dtype=np.int64), MD, DC), MD)
    site = np.where(excess_tasks(site == UAV, max_uav_tasks(scenario), rng), DC, site)
    site = np.where(excess_tasks(site != MD, max_offloaded_tasks(scenario), rng), MD, site)
    return normalize(scenario, clipped(scenario, decision, site))


def clipped(scenario: Scenario, decision: Decision, site: np.ndarray) -> Decision:
    """``decision`` with sites ``site`` and every continuous variable clipped into its bounds."""
    p = scenario.params
    return Decision(
        site=site,
        channels=np.clip(decision.channels, p.C_min, p.C_max),
        p_md=np.clip(decision.p_md, p.p_md_min, p.p_md_max),
        f_md=np.clip(decision.f_md, p.f_md_min, p.f_md_max),
        p_uav=np.clip(decision.p_uav, p.p_uav_min, p.p_uav_max),
        f_uav=np.clip(decision.f_uav, p.f_uav_min, p.f_uav_max),
    )


def normalize(scenario: Scenario, decision: Decision) -> Decision:
    """Scale channels and UAV frequencies into their budgets and zero unused entries.

    Works for integer sites and fractions alike: an entry is used when the share of the
    task that needs it is positive (docs/model.md section 5, ``partial``).
    """
    p = scenario.params
    offloaded, on_uav, local = site_masks(decision)
    uploads = any_task_of_md(offloaded, scenario.task_md, scenario.K)
    computes = any_task_of_md(local, scenario.task_md, scenario.K)
    channels = scale_into_budget(decision.channels, offloaded, p.C_min, p.N_c)
    f_uav = scale_into_budget(decision.f_uav, on_uav, p.f_uav_min, p.F_U)
    return Decision(
        site=decision.site,
        channels=np.where(offloaded, channels, 0.0),
        p_md=np.where(uploads, decision.p_md, 0.0),
        f_md=np.where(computes, decision.f_md, 0.0),
        p_uav=np.where(offloaded, decision.p_uav, 0.0),
        f_uav=np.where(on_uav, f_uav, 0.0),
    )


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
    """(size, n) sites uniform among those the links allow."""
    allowed = allowed_sites(scenario, link).astype(float)
    u = rng.random((size, scenario.n_tasks))
    cdf = np.cumsum(allowed / allowed.sum(axis=-1, keepdims=True), axis=-1)
    return np.minimum((u[..., None] >= cdf[None]).sum(axis=-1), DC).astype(np.int64)


def random_decisions(scenario: Scenario, link: Links, rng: np.random.Generator, size: int) -> Decision:
    """``size`` random feasible decisions (the RAN method of docs/model.md section 8, repaired)."""
    sites = random_sites(scenario, link, rng, size)
    return repair(scenario, link, Decision(site=sites, **uniform_continuous(scenario, rng, size)), rng)
