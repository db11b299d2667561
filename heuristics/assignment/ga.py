"""GA: the paper's genetic-algorithm benchmark (from [Wei2019]; docs/model.md section 8).

The paper gives no GA settings; these are ours (``GaSettings``). Genome: one integer gene
per task (its site, MD | UAV | DC; for a fleet one of the ``2U + 1`` sites of
``formulations.core.model.fleet_sites``, docs/model.md section 12) and the real genes of
``heuristics.assignment.encoding`` (``p_md``,
``f_md`` per MD, ``p_uav``, ``f_uav`` per task, in the unit cube). Channels are one random
draw per solve, as in PSO (paper: "the other parameters are still randomly generated").

Generation (the initial population is iteration 1, each later generation one iteration):

1. ``pop_size - n_elites`` parents by ``tournament`` selection (size ``tournament_size``,
   lower objective wins), paired in order;
2. with probability ``crossover_rate`` a pair recombines: uniform crossover of the site
   genes (each gene from either parent with probability 1/2) and BLX-alpha blend
   crossover of the real genes (child gene ~ U[lo - alpha d, hi + alpha d] clipped to
   [0, 1], ``d = hi - lo`` of the parents' genes); otherwise the children copy the parents;
3. mutation, each gene with probability ``mutation_rate / L`` (L genes): a site gene is
   redrawn among the sites the links allow, a real gene gets ``N(0, mutation_sigma^2)``
   noise and is clipped to [0, 1];
4. elitism: the ``n_elites`` best individuals survive unchanged; the children are
   repaired and scored by one model call (``heuristics.assignment.encoding.Problem``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations.core.model import Scenario, links
from formulations.core.result import Callback, SolveResult, make_rng
from formulations.core.feasibility import allowed_sites, random_sites
from formulations.core.ranges import Range
from formulations.core.settings import Rule, Settings, setting
from formulations.core.termination import CONVERGING, Termination
from heuristics.assignment.encoding import Problem, random_channels
from heuristics.assignment.swarm import RunLog

#: The largest population (``pop_size``), as PSO's swarm.
MAX_POPULATION = 100_000


@dataclass(frozen=True, kw_only=True)
class GaSettings(Settings):
    """Our GA defaults (the paper gives none); population as large as PSO's swarm, stopped
    as PSO (``termination``)."""

    pop_size: int = setting(40, Range(lo=1, hi=MAX_POPULATION, integer=True), scales="genes")
    tournament_size: int = setting(2, Range(lo=1, hi=64, integer=True),
                                   rules=(Rule("at most pop_size", lambda s: s.tournament_size <= s.pop_size),))
    crossover_rate: float = setting(0.9, Range(lo=0.0, hi=1.0))
    blend_alpha: float = setting(0.5, Range(lo=0.0, hi=10.0))
    mutation_rate: float = setting(1.0, Range(lo=0.0, hi=100.0))
    mutation_sigma: float = setting(0.1, Range(lo=0.0, hi=10.0))
    n_elites: int = setting(2, Range(lo=0, hi=MAX_POPULATION - 1, integer=True),
                            rules=(Rule("below pop_size", lambda s: s.n_elites < s.pop_size),))
    termination: Termination = setting(Termination(max_iterations=100, patience=5), uses=CONVERGING,
                                       needs=("max_iterations",))


def tournament(fit: np.ndarray, n_select: int, size: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``n_select`` winners, each the fittest of ``size`` uniformly drawn contestants."""
    contestants = rng.integers(0, len(fit), (n_select, size))
    return contestants[np.arange(n_select), np.argmin(fit[contestants], axis=1)]


def uniform_crossover(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two children taking each gene from either parent with probability 1/2."""
    mask = rng.random(a.shape) < 0.5
    return np.where(mask, a, b), np.where(mask, b, a)


def blend_crossover(a: np.ndarray, b: np.ndarray, alpha: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """BLX-alpha: children uniform in ``[lo - alpha d, hi + alpha d]`` per gene, clipped to [0, 1]."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    low, high = lo - alpha * (hi - lo), hi + alpha * (hi - lo)
    return np.clip(rng.uniform(low, high), 0.0, 1.0), np.clip(rng.uniform(low, high), 0.0, 1.0)


def mutate_sites(sites: np.ndarray, allowed: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Redraw each site gene with probability ``rate``, uniformly among its ``allowed`` (n, 2U + 1) sites."""
    u = rng.random(sites.shape)
    cdf = np.cumsum(allowed / allowed.sum(axis=-1, keepdims=True), axis=-1)
    redrawn = np.minimum((rng.random(sites.shape)[..., None] >= cdf).sum(axis=-1), allowed.shape[-1] - 1)
    return np.where(u < rate, redrawn, sites)


def mutate_reals(u: np.ndarray, rate: float, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise ``N(0, sigma^2)`` on each gene with probability ``rate``, clipped to [0, 1]."""
    hit = rng.random(u.shape) < rate
    return np.clip(u + np.where(hit, rng.normal(0.0, sigma, u.shape), 0.0), 0.0, 1.0)


def offspring(sites, reals, fit, allowed, n_children: int, settings: GaSettings, rng: np.random.Generator):
    """Steps 1-3 of a generation: ``n_children`` (sites, reals) from the current population."""
    n_pairs = (n_children + 1) // 2
    parents = tournament(fit, 2 * n_pairs, settings.tournament_size, rng).reshape(2, n_pairs)
    (sa, sb), (ra, rb) = sites[parents], reals[parents]
    cross = rng.random(n_pairs) < settings.crossover_rate
    s1, s2 = uniform_crossover(sa, sb, rng)
    r1, r2 = blend_crossover(ra, rb, settings.blend_alpha, rng)
    child_sites = np.concatenate([np.where(cross[:, None], s1, sa), np.where(cross[:, None], s2, sb)])[:n_children]
    child_reals = np.concatenate([np.where(cross[:, None], r1, ra), np.where(cross[:, None], r2, rb)])[:n_children]
    rate = settings.mutation_rate / max(sites.shape[1] + reals.shape[1], 1)
    return (mutate_sites(child_sites, allowed, rate, rng),
            mutate_reals(child_reals, rate, settings.mutation_sigma, rng))


def solve(scenario: Scenario, *, at=None, settings: GaSettings | None = None, rng=None, callback: Callback | None = None) -> SolveResult:
    """The GA on one batch at UAV position ``at`` (default: the UAV start).

    Draws from one generator, in order: the channels, the initial population, then per
    generation the selection, crossover, mutation and the repair's random choices.
    """
    settings = settings or GaSettings()
    run_log = RunLog(settings, callback)
    gen, seed = make_rng(rng)
    link = links(scenario, at)
    problem = Problem(scenario, link, random_channels(scenario, gen), gen)
    allowed = allowed_sites(scenario, link).astype(float)
    P = settings.pop_size
    cut = run_log.too_slow(scenario, link, P)
    if cut is not None:
        return run_log.result("ga", scenario, link, cut, seed, {"channels": problem.channels.tolist()})

    sites = random_sites(scenario, link, gen, P)
    reals = gen.random((P, problem.n_reals))
    fit, decisions = problem.fitness(sites, reals)
    g = int(np.argmin(fit))
    best_fit, best = fit[g], decisions[g]
    n_children = P - settings.n_elites
    while not run_log.record(best_fit, len(fit) if not run_log.history else n_children):
        child_sites, child_reals = offspring(sites, reals, fit, allowed, n_children, settings, gen)
        child_fit, decisions = problem.fitness(child_sites, child_reals)
        m = int(np.argmin(child_fit))
        if child_fit[m] < best_fit:
            best_fit, best = child_fit[m], decisions[m]
        elite = np.argsort(fit, kind="stable")[: settings.n_elites]
        sites = np.concatenate([sites[elite], child_sites])
        reals = np.concatenate([reals[elite], child_reals])
        fit = np.concatenate([fit[elite], child_fit])
    return run_log.result("ga", scenario, link, best, seed, {"channels": problem.channels.tolist()})
