"""PSO: the paper's Algorithm 1 (task assignment, power and frequency allocation).

Particle (paper: ``s_m = (x_ij, p_j, f_j)``; docs/model.md section 8): a position ``X`` in the
unit cube holding one site coordinate per task, then ``p_md``, ``f_md`` (per MD) and the
UAV VMs' ``p_uav``, ``f_uav`` (per task), each real mapped linearly onto its bounds
(``heuristics.assignment.encoding``). Site decoding: task i runs at ``min(floor(3 X_i), 2)``
(MD | UAV | DC for ``X_i`` in [0, 1/3) | [1/3, 2/3) | [2/3, 1]); for a fleet of U UAVs at
the site ``k = min(floor((2U + 1) X_i), 2U)`` of ``formulations.core.model.fleet_sites``
(docs/model.md section 12). In the ``partial`` variant each task has 3 coordinates and its
site fractions are ``X_i / sum(X_i)`` (all-zero -> MD); a fleet adds one coordinate per
task after them, its UAV ``min(floor(U X), U - 1)``. Every decoded particle is repaired
into the budgets before it is scored (``heuristics.assignment.encoding.Problem``); channels
are one random draw per solve.

Update (Algorithm 1 lines 8-15, the standard inertia-weight PSO of [Zhang2015]):

    V <- clip(IP V + AP1 r1 (pBest - X) + AP2 r2 (gBest - X), -v_max, v_max),
    X <- clip(X + V, 0, 1)   (a velocity component pushing out of a wall is zeroed),

``r1, r2 ~ U[0, 1]`` per particle and dimension, IP = 0.65, AP1 = AP2 = 2.0 (paper Table
III). ``v_max`` (ours; the paper gives none) keeps the swarm bounded: with IP = 0.65 and
AP1 + AP2 = 4 the unclamped update is outside the stable region. pBest_m is replaced when
``fit(X_m) < fit(pBest_m)``; gBest is the best pBest. Deviation, so the whole swarm is
scored by one model call: the update is synchronous (gBest is refreshed once per
iteration, after all particles moved), not particle by particle as the pseudo-code's
inner loop. Initial positions are uniform in the cube (paper: "uniformly sampling"),
initial velocities uniform in ``[-v_max, v_max]``. Termination: ``settings.termination``
(``formulations.core.termination.Termination``: the paper's xi = 0.01, 100 iterations).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations.core.jit import njit
from formulations.core.model import Scenario, links
from formulations.core.result import Callback, SolveResult, make_rng
from formulations.core.ranges import Range
from formulations.core.settings import Settings, setting
from formulations.core.termination import CONVERGING, Termination
from heuristics.assignment import replay
from heuristics.assignment.encoding import ChannelRule, Problem, random_channels
from heuristics.assignment.swarm import RunLog

#: The weights of the velocity update (IP, AP1, AP2).
WEIGHT = Range(lo=0.0, hi=10.0)


@dataclass(frozen=True, kw_only=True)
class PsoSettings(Settings):
    """Algorithm 1's parameters: paper Table III (IP, AP1, AP2, xi) and our choices;
    ``termination``: 100 iterations, or 5 iterations in a row improving by less than xi."""

    n_particles: int = setting(40, Range(lo=1, hi=100_000, integer=True), scales="genes")
    inertia: float = setting(0.65, WEIGHT)
    c1: float = setting(2.0, WEIGHT)
    c2: float = setting(2.0, WEIGHT)
    v_max: float = setting(0.2, Range(lo=0.0, hi=1.0, lo_open=True))
    partial: bool = setting(False)
    termination: Termination = setting(Termination(max_iterations=100, patience=5), uses=CONVERGING,
                                       needs=("max_iterations",))


def velocity(v, x, pbest, gbest, rng: np.random.Generator, *, inertia: float, c1: float, c2: float, v_max: float) -> np.ndarray:
    """``clip(IP V + AP1 r1 (pBest - X) + AP2 r2 (gBest - X), -v_max, v_max)``, r ~ U[0, 1]
    (compiled: ``_velocity_rows``, numpy's floats)."""
    r1 = rng.random(x.shape)
    r2 = rng.random(x.shape)
    x = np.ascontiguousarray(x, dtype=float)
    rows = x.reshape(-1, x.shape[-1])
    v, pbest = (np.ascontiguousarray(np.broadcast_to(a, x.shape), dtype=float).reshape(rows.shape) for a in (v, pbest))
    gbest = np.ascontiguousarray(gbest, dtype=float).reshape(-1, x.shape[-1])
    return _velocity_rows(v, rows, pbest, gbest, r1.reshape(rows.shape), r2.reshape(rows.shape), float(inertia),
                          float(c1), float(c2), float(v_max)).reshape(x.shape)


@njit(cache=True)
def _velocity_rows(v, x, pbest, gbest, r1, r2, inertia, c1, c2, v_max):  # pragma: no cover - compiled
    """``velocity`` on rows (P, D) (``gbest``: one row, or one per particle), in numpy's order
    of operations: ``((IP v + (c1 r1) (pBest - x)) + (c2 r2) (gBest - x))`` clipped to
    ``[-v_max, v_max]``."""
    out = np.empty_like(v)
    for r in range(x.shape[0]):
        g = gbest[r % gbest.shape[0]]
        for i in range(x.shape[1]):
            u = inertia * v[r, i] + c1 * r1[r, i] * (pbest[r, i] - x[r, i]) + c2 * r2[r, i] * (g[i] - x[r, i])
            out[r, i] = -v_max if u < -v_max else (v_max if u > v_max else u)
    return out


def move(x, v) -> tuple[np.ndarray, np.ndarray]:
    """``X + V`` clipped to the unit cube; velocity components that hit a wall are zeroed."""
    y = x + v
    inside = (y >= 0.0) & (y <= 1.0)
    return np.clip(y, 0.0, 1.0), np.where(inside, v, 0.0)


def personal_best(x, fit, pbest, pbest_fit) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 1 line 10: ``pBest_m <- X_m`` where ``fit(X_m) < fit(pBest_m)``; also the mask."""
    better = fit < pbest_fit
    return np.where(better[:, None], x, pbest), np.where(better, fit, pbest_fit), better


def leader(pbest_fit, best_fit) -> tuple[int, bool]:
    """The swarm's leader after an update: the first particle of least personal best
    ``m = argmin pBest_fit`` and whether it beats the known best, ``pBest_fit[m] < best_fit``
    (then gBest moves to it; otherwise it stays, even on a tie)."""
    m = int(np.argmin(pbest_fit))
    return m, bool(pbest_fit[m] < best_fit)


def sites_from_positions(pos: np.ndarray, partial: bool, n_uav: int = 1) -> np.ndarray:
    """Site coordinates -> integer sites ``min(floor(3 X), DC)`` (P, n) (a fleet's ``2U + 1``
    sites ``min(floor((2U + 1) X), 2U)``), or fractions (P, n, 3)."""
    if not partial:
        return np.minimum(np.floor((2 * n_uav + 1) * pos), 2 * n_uav).astype(np.int64)
    x = pos.reshape(len(pos), -1, 3)
    total = x.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, x / total, np.eye(3)[0])


def uav_coordinates(scenario: Scenario, partial: bool) -> int:
    """The particle's UAV coordinates: one per task for a fleet's ``partial`` variant, else 0
    (integer sites carry their UAV, one UAV needs none)."""
    return scenario.n_tasks if partial and scenario.n_uav > 1 else 0


def uavs_from_positions(pos: np.ndarray, n_uav: int) -> np.ndarray | None:
    """UAV coordinates (P, n) -> UAVs ``min(floor(U X), U - 1)``; None when there are none."""
    return np.minimum(np.floor(n_uav * pos), n_uav - 1).astype(np.int64) if pos.shape[-1] else None


def solve(scenario: Scenario, *, at=None, settings: PsoSettings | None = None, rng=None, callback: Callback | None = None,
          on_scored=None, memo=None) -> SolveResult:
    """Algorithm 1 on one batch at UAV position ``at`` (default: the UAV start); ``on_scored``, ``memo``: ``run``."""
    return run(scenario, at=at, settings=settings or PsoSettings(), rng=rng, callback=callback, method="pso",
               on_scored=on_scored, memo=memo)


def run(scenario: Scenario, *, at, settings: PsoSettings, rng, callback: Callback | None, method: str,
        channel_rule: ChannelRule | None = None, on_scored=None, memo=None) -> SolveResult:
    """The PSO loop; ``channel_rule`` (CA) replaces the random channels of the repaired particles.

    Draws from one generator, in order: the channels, the initial positions and
    velocities, then per iteration r1, r2 and the repair's random choices.
    ``info["channels"]`` is the channel draw (used where no rule replaces it).
    ``on_scored(decisions, fit)``, if given, sees every scored population (repaired
    decisions (P, ...) and fitness (P,)), in order (``heuristics.assignment.replay``).
    ``memo`` (``encoding.DecodeMemo``) reuses the decoded populations of earlier runs.
    """
    run_log = RunLog(settings, callback)
    gen, seed = make_rng(rng)
    link = links(scenario, at)
    problem = Problem(scenario, link, random_channels(scenario, gen), gen, channel_rule, memo)
    n_site = scenario.n_tasks * (3 if settings.partial else 1)
    n_pick = n_site + uav_coordinates(scenario, settings.partial)
    P, D = settings.n_particles, n_pick + problem.n_reals
    cut = run_log.too_slow(scenario, link, P)
    if cut is not None:
        return run_log.result(method, scenario, link, cut, seed, {"channels": problem.channels.tolist()})

    def fitness(x):
        fit, decisions = problem.fitness(sites_from_positions(x[:, :n_site], settings.partial, scenario.n_uav),
                                         x[:, n_pick:], uavs_from_positions(x[:, n_site:n_pick], scenario.n_uav))
        if on_scored is not None:
            on_scored(decisions, fit)
        return fit, decisions

    x = gen.random((P, D))
    v = gen.uniform(-settings.v_max, settings.v_max, (P, D))
    fit, decisions = fitness(x)
    pbest, pbest_fit = x.copy(), fit
    g = int(np.argmin(pbest_fit))
    best = decisions[g]
    while not run_log.record(pbest_fit[g], P):
        v = velocity(v, x, pbest, pbest[g], gen, inertia=settings.inertia, c1=settings.c1, c2=settings.c2, v_max=settings.v_max)
        x, v = move(x, v)
        fit, decisions = fitness(x)
        best_fit = pbest_fit[g]
        pbest, pbest_fit, _ = personal_best(x, fit, pbest, pbest_fit)
        m, improved = leader(pbest_fit, best_fit)
        if improved:
            g, best = m, decisions[m]
    return run_log.result(method, scenario, link, best, seed, {"channels": problem.channels.tolist()})


def replayable(settings: PsoSettings) -> bool:
    """Runs that are a function of their comparisons' outcomes: no time limit (the clock is
    not a function of q) and the absolute ``xi`` of the paper (not ``xi_relative``)."""
    return settings.termination.time_limit is None and settings.termination.xi_relative is None


def _termination_tests(hist: list[int], flat: np.ndarray, settings: PsoSettings, stop_reason: str):
    """The tests of ``Termination.converged`` (absolute xi) that kept the run going and stopped it.

    After n iterations (n > patience) the run goes on iff some of the last ``patience``
    drops ``h(i-1) - h(i)`` is ``>= xi``: the recorded drop with the largest margin is the
    test kept; the last iteration stopped on ``converged`` needs every drop ``< xi``.
    """
    term = settings.termination
    tests = []
    if term.patience is None:
        return tests
    n_iter = len(hist)
    for n in range(term.patience + 1, n_iter + 1):
        window = [(hist[i - 1], hist[i]) for i in range(n - term.patience, n)]
        if n == n_iter:
            if stop_reason == "converged":
                tests += [(a, b, term.xi, True) for a, b in window]
            continue
        a, b = max(window, key=lambda ab: flat[ab[0]] - flat[ab[1]])
        tests.append((a, b, term.xi, False))
    return tests


def comparisons(fit: np.ndarray, settings: PsoSettings, stop_reason: str) -> tuple[replay.Comparisons, int] | None:
    """The comparisons of a run of ``run`` from its fitness matrix ``fit`` (iterations, P),
    replaying its bookkeeping (``personal_best``, ``leader``, the termination test) on
    candidate indices, and the flat index of its answer; None if the run is not
    ``replayable`` (the contract of ``heuristics.assignment.replay``)."""
    if not replayable(settings):
        return None
    n_iter, P = fit.shape
    flat = fit.reshape(-1)
    pb = np.arange(P)
    g = int(np.argmin(flat[pb]))
    parts = [replay.argmin_tests(pb, g)]
    best = int(pb[g])
    hist = [best]
    for k in range(1, n_iter):
        cand = k * P + np.arange(P)
        pb_new, _, better = personal_best(cand[:, None], flat[cand], pb[:, None], flat[pb])
        parts.append(replay.Comparisons.of(cand, pb, 0.0, better))
        pb = pb_new[:, 0]
        m, improved = leader(flat[pb], flat[best])
        if improved:
            parts += [replay.argmin_tests(pb, m), replay.Comparisons.of([pb[m]], [best], 0.0, True)]
            best = int(pb[m])
        else:
            others = pb[pb != best]
            parts.append(replay.Comparisons.of(others, np.full(len(others), best), 0.0, False))
        hist.append(best)
    parts.append(replay.as_comparisons(_termination_tests(hist, flat, settings, stop_reason)))
    return replay.Comparisons.concat(parts), best


def replayer(scenario: Scenario, *, settings: PsoSettings | None = None, seed: int, callback=None) -> replay.TracedReplay:
    """The traced solves of this method at fixed ``seed`` (the ``replay`` capability,
    ``heuristics.assignment.replay``; used by the stop search, docs/tdo.md)."""
    return replay.TracedReplay(solve, scenario, settings=settings or PsoSettings(), seed=seed, comparisons=comparisons,
                               callback=callback)
