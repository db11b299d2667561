"""CA: PSO (Algorithm 1) plus the paper's Gamma channel rule (docs/model.md section 8, paper eq. 1).

Every particle is decoded and repaired as in PSO; then the channels of its offloaded
tasks (the tasks that use channels, after repair) are set by

    w_ij = beta^alpha / Gamma(alpha) * s_ij^(alpha-1) * exp(-beta s_ij),   s_ij in Mbit,
    C_ij = N_c w_ij / sum_{offloaded} w,

alpha = beta = 2 (the paper prints ``e^{+beta s}``, a typo: docs/model.md), so all ``N_c``
channels go to the tasks that transmit, and finally projected onto ``[C_min, C_max]``
keeping the sum at ``N_c`` (``project_onto_budget``). Local tasks get 0 channels.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np
from scipy.special import gamma as gamma_fn

from formulations.core.model import Scenario
from formulations.core.result import Callback, SolveResult
from heuristics.assignment import pso


@dataclass(frozen=True, kw_only=True)
class CaSettings(pso.PsoSettings):
    """PSO's settings plus the Gamma rule's shape ``alpha`` and rate ``beta`` (paper: 2, 2)."""

    alpha: float = 2.0
    beta: float = 2.0


def gamma_weights(s_mbit, alpha: float, beta: float) -> np.ndarray:
    """Paper eq. (1): ``w = beta^alpha / Gamma(alpha) s^(alpha-1) exp(-beta s)``, s in Mbit."""
    s = np.asarray(s_mbit, dtype=float)
    return beta**alpha / gamma_fn(alpha) * s ** (alpha - 1.0) * np.exp(-beta * s)


def project_onto_budget(values, used, lower: float, upper: float, total: float) -> np.ndarray:
    """Euclidean projection of each row's used entries onto ``{lower <= C <= upper, sum C = total}``.

    The projection is ``clip(C + tau, lower, upper)`` with ``tau`` solving
    ``g(tau) = sum clip(C + tau) = total``; ``g`` is piecewise linear and non-decreasing with
    breakpoints ``lower - C_i`` and ``upper - C_i``, so ``tau`` is found exactly by
    evaluating ``g`` at every breakpoint and interpolating in the bracketing segment. If
    ``m upper <= total`` every used entry is ``upper``; if ``m lower >= total`` every used
    entry is ``lower``. Unused entries are returned unchanged. Rows (..., n).
    """
    v = np.asarray(values, dtype=float)
    used = np.broadcast_to(np.asarray(used, dtype=bool), v.shape)
    if v.shape[-1] == 0:
        return v.copy()
    bp = np.concatenate([lower - v, upper - v], axis=-1)
    on = np.concatenate([used, used], axis=-1)
    g = np.sum(np.where(used[..., None, :], np.clip(v[..., None, :] + bp[..., :, None], lower, upper), 0.0), axis=-1)
    i_lo = np.argmax(np.where(on & (g <= total), bp, -np.inf), axis=-1, keepdims=True)
    i_hi = np.argmin(np.where(on & (g >= total), bp, np.inf), axis=-1, keepdims=True)
    all_lower = ~np.take_along_axis(on & (g <= total), i_lo, -1)
    all_upper = ~np.take_along_axis(on & (g >= total), i_hi, -1)
    t_lo, t_hi = np.take_along_axis(bp, i_lo, -1), np.take_along_axis(bp, i_hi, -1)
    g_lo, g_hi = np.take_along_axis(g, i_lo, -1), np.take_along_axis(g, i_hi, -1)
    slope = np.where(g_hi > g_lo, (t_hi - t_lo) / np.where(g_hi > g_lo, g_hi - g_lo, 1.0), 0.0)
    C = np.clip(v + t_lo + (total - g_lo) * slope, lower, upper)
    C = np.where(all_upper, upper, np.where(all_lower, lower, C))
    return np.where(used, C, v)


def gamma_channels(scenario: Scenario, offloaded: np.ndarray, *, alpha: float = 2.0, beta: float = 2.0) -> np.ndarray:
    """CA's channels (P, n) for the offloaded tasks (P, n) of each candidate; 0 elsewhere."""
    p = scenario.params
    w = np.where(offloaded, gamma_weights(scenario.s / 1e6, alpha, beta), 0.0)
    total = w.sum(axis=-1, keepdims=True)
    m = offloaded.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(total > 0, w / total, 1.0 / np.maximum(m, 1))
    C = project_onto_budget(p.N_c * share, offloaded, p.C_min, p.C_max, p.N_c)
    return np.where(offloaded, C, 0.0)


def solve(scenario: Scenario, *, at=None, settings: CaSettings | None = None, rng=None, callback: Callback | None = None) -> SolveResult:
    """CA on one batch at UAV position ``at`` (default: the UAV start)."""
    settings = settings or CaSettings()
    rule = partial(gamma_channels, alpha=settings.alpha, beta=settings.beta)
    return pso.run(scenario, at=at, settings=settings, rng=rng, callback=callback, method="ca", channel_rule=rule)
