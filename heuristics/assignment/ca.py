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
    breakpoints ``a_i = lower - C_i`` (entry i leaves ``lower``) and ``b_i = upper - C_i``
    (it reaches ``upper``). With the breakpoints of a row sorted, ``g`` at the k-th one is

        g(t_k) = lower #{a_i > t_k} + upper #{b_i <= t_k} + sum_{a_i <= t_k < b_i} (C_i + t_k),

    cumulative counts and sums of the sorted events (O(n log n) per row); ``tau`` is found
    exactly by interpolating in the segment where ``g`` crosses ``total``. If
    ``m upper <= total`` every used entry is ``upper``; if ``m lower >= total`` every used
    entry is ``lower``. Unused entries are returned unchanged. Rows (..., n).
    """
    v = np.asarray(values, dtype=float)
    used = np.broadcast_to(np.asarray(used, dtype=bool), v.shape)
    n = v.shape[-1]
    if n == 0:
        return v.copy()
    m = used.sum(axis=-1, keepdims=True)
    bp = np.concatenate([np.where(used, lower - v, np.inf), np.where(used, upper - v, np.inf)], axis=-1)
    order = np.argsort(bp, axis=-1, kind="stable")
    t = np.take_along_axis(bp, order, -1)
    live = np.isfinite(t)
    enters = (order < n) & live
    leaves = (order >= n) & live
    c = np.take_along_axis(np.concatenate([v, v], axis=-1), order, -1)
    n_in, n_out = np.cumsum(enters, axis=-1), np.cumsum(leaves, axis=-1)
    s_mid = np.cumsum(np.where(enters, c, 0.0), axis=-1) - np.cumsum(np.where(leaves, c, 0.0), axis=-1)
    t_live = np.where(live, t, 0.0)
    g = lower * (m - n_in) + upper * n_out + s_mid + t_live * (n_in - n_out)
    g = np.where(live, g, np.inf)
    i_hi = np.argmax(g >= total, axis=-1)[..., None]
    i_lo = np.maximum(i_hi - 1, 0)
    t_lo, t_hi = np.take_along_axis(t_live, i_lo, -1), np.take_along_axis(t_live, i_hi, -1)
    g_lo, g_hi = np.take_along_axis(g, i_lo, -1), np.take_along_axis(g, i_hi, -1)
    with np.errstate(invalid="ignore"):  # rows whose answer is all-lower / all-upper / unused
        slope = np.where(g_hi > g_lo, (t_hi - t_lo) / np.where(g_hi > g_lo, g_hi - g_lo, 1.0), 0.0)
        tau = np.where(g_lo >= total, t_lo, t_lo + (total - g_lo) * slope)
    C = np.clip(v + tau, lower, upper)
    C = np.where(m * upper <= total, upper, np.where(m * lower >= total, lower, C))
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


def solve(scenario: Scenario, *, at=None, settings: CaSettings | None = None, rng=None, callback: Callback | None = None,
          on_scored=None) -> SolveResult:
    """CA on one batch at UAV position ``at`` (default: the UAV start); ``on_scored``: ``pso.run``."""
    settings = settings or CaSettings()
    rule = partial(gamma_channels, alpha=settings.alpha, beta=settings.beta)
    return pso.run(scenario, at=at, settings=settings, rng=rng, callback=callback, method="ca", channel_rule=rule,
                   on_scored=on_scored)


def replayer(scenario: Scenario, *, settings: CaSettings | None = None, seed: int):
    """The traced solves of this method at fixed ``seed``, replayable along a range piece
    (``heuristics.assignment.replay``; used by the stop search, docs/tdo.md)."""
    from heuristics.assignment.replay import SwarmReplay

    return SwarmReplay(solve, scenario, settings=settings or CaSettings(), seed=seed)
