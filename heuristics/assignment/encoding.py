"""How the population heuristics (PSO, CA, GA) encode, repair and score candidates.

A candidate is a *site part* and a *real part*:

- real part ``u`` in the unit cube ``[0, 1]^(2K + 2n)``, laid out as ``p_md`` (K),
  ``f_md`` (K), ``p_uav`` (n), ``f_uav`` (n); each gene maps linearly onto its bounds
  (docs/model.md section 4 table), ``v = lo + u (hi - lo)``, so every dimension has the same
  scale for velocities and mutations;
- site part: integer sites ``(P, n)``, one of the ``2U + 1`` sites ``k`` of
  ``formulations.core.model.fleet_sites`` per task (MD, UAV, DC for one UAV; GA genes; PSO
  floors its positions first, see ``heuristics.assignment.pso.sites_from_positions``), or
  fractions ``(P, n, 3)`` for the ``partial`` variant (docs/model.md section 5), with a
  fleet's UAV per task (``uav``, (P, n)).

Channels are not searched (paper, section V: "the other parameters are still randomly
generated"): one draw ``C_ij ~ U[C_min, C_max]`` per task per solve, fixed for the whole
run so fitness is a deterministic function of the candidate (``random_channels``). CA
replaces them by a rule of the repaired sites (``heuristics.assignment.ca.gamma_channels``).

Every candidate is repaired into the feasible set before it is scored, and the repaired
decision is what is kept and returned: integer sites with ``formulations.core.feasibility.repair``
(forbidden sites -> MD, at most ``floor(F_U / f_uav_min)`` tasks on each UAV, excess to
the DC via the same UAV, bounds clipped, channels and UAV frequencies scaled into each
UAV's ``N_c`` and ``F_U``), fractions with ``repair_fractions`` (the same steps on
fractions). The whole population is scored by one ``formulations.core.model.evaluate`` call.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, fields, replace
from typing import Callable

import numpy as np

from formulations.core.model import DC, MD, UAV, Decision, Links, Scenario, per_params, scored_objective
from formulations.core.feasibility import (clipped, decision_at_sites, excess_tasks, max_offloaded_tasks, max_uav_tasks,
                                           normalize, repair)

ChannelRule = Callable[[Scenario, np.ndarray, np.ndarray], np.ndarray]
"""``rule(scenario, offloaded (P, n) bool, uav (P, n)) -> channels (P, n)`` of the repaired candidates."""


def random_channels(scenario: Scenario, rng: np.random.Generator) -> np.ndarray:
    """One draw ``C_ij ~ U[C_min, C_max]`` per task (paper: channels random within bounds)."""
    p = scenario.params
    return rng.uniform(p.C_min, p.C_max, scenario.n_tasks)


def real_bounds(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the real genes: ``p_md``, ``f_md`` (K each), ``p_uav``, ``f_uav`` (n each)."""
    lo, hi, _ = _gene_scale(scenario.params, scenario.K, scenario.n_tasks)
    return lo.copy(), hi.copy()


@per_params
def _gene_scale(p, K: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``lo``, ``hi`` and ``hi - lo`` of the real genes (read-only), per parameter set and size."""
    lo = np.concatenate([np.full(K, p.p_md_min), np.full(K, p.f_md_min), np.full(n, p.p_uav_min), np.full(n, p.f_uav_min)])
    hi = np.concatenate([np.full(K, p.p_md_max), np.full(K, p.f_md_max), np.full(n, p.p_uav_max), np.full(n, p.f_uav_max)])
    span = hi - lo
    for a in (lo, hi, span):
        a.setflags(write=False)
    return lo, hi, span


def n_real_genes(scenario: Scenario) -> int:
    return 2 * scenario.K + 2 * scenario.n_tasks


def continuous(scenario: Scenario, u: np.ndarray) -> dict:
    """Decode unit-cube reals ``u`` (P, 2K + 2n) into ``p_md``, ``f_md``, ``p_uav``, ``f_uav``."""
    K, n = scenario.K, scenario.n_tasks
    lo, _, span = _gene_scale(scenario.params, K, n)
    v = lo + np.clip(u, 0.0, 1.0) * span
    return {"p_md": v[..., :K], "f_md": v[..., K:2 * K], "p_uav": v[..., 2 * K:2 * K + n], "f_uav": v[..., 2 * K + n:]}


def unit_reals(scenario: Scenario, decision: Decision) -> np.ndarray:
    """The inverse of ``continuous``: a decision's powers and frequencies in unit-cube genes."""
    lo, hi = real_bounds(scenario)
    v = np.concatenate([decision.p_md, decision.f_md, decision.p_uav, decision.f_uav], axis=-1)
    return np.clip((v - lo) / (hi - lo), 0.0, 1.0)


def offloaded_mask(site: np.ndarray) -> np.ndarray:
    """(P, n): tasks sent to the UAV or the DC (for fractions: any positive share of them)."""
    if site.ndim == 3:
        return (site[..., UAV] + site[..., DC]) > 0
    return site != MD


def repair_fractions(scenario: Scenario, link: Links, decision: Decision, rng: np.random.Generator) -> Decision:
    """``formulations.core.feasibility.repair`` for the ``partial`` variant (fractions (P, n, 3)),
    UAV by UAV for a fleet.

    1. UAVs out of the fleet are clipped; negative shares and shares of sites the task's
    UAV's link forbids become 0; a task left with no share runs on its MD; shares are
    renormalized to sum 1. 2. At most ``max_uav_tasks`` tasks with a UAV share on each
    UAV: the UAV share of random excess tasks moves to the DC. 3. At most
    ``max_offloaded_tasks`` offloaded tasks per UAV: random excess run on their MD.
    4. Bounds clipped, budgets scaled, unused entries zeroed (``formulations.core.feasibility.normalize``).
    """
    U = scenario.n_uav
    uav = np.clip(decision.uav, 0, U - 1)
    can = link.uav_can()[uav, scenario.task_md]
    x = np.maximum(np.asarray(decision.site, dtype=float), 0.0)
    x = np.where(np.stack([np.ones_like(can), can, can], axis=-1), x, 0.0)
    x[..., MD] = np.where(x.sum(axis=-1) > 0, x[..., MD], 1.0)
    x = x / x.sum(axis=-1, keepdims=True)
    move = excess_tasks(x[..., UAV] > 0, max_uav_tasks(scenario), rng, uav, U)
    x[..., DC] += np.where(move, x[..., UAV], 0.0)
    x[..., UAV] = np.where(move, 0.0, x[..., UAV])
    local = excess_tasks(offloaded_mask(x), max_offloaded_tasks(scenario), rng, uav, U)
    x = np.where(local[..., None], np.eye(3)[MD], x)
    return normalize(scenario, clipped(scenario, replace(decision, uav=uav), x))


class DecodeMemo:
    """Repaired populations already decoded, for runs that repeat each other's candidates
    (seeded swarm runs at the slots of one range piece: the stop search, docs/tdo.md).

    ``Problem.decisions`` is a deterministic function of the links' ``can_offload``, the
    channel draw, the generator's state and the candidates (the gains do not enter it), and
    it leaves the generator in a state fixed by the same inputs. The memo maps exactly these
    inputs to the repaired population and that final state, so a hit returns what decoding
    would return and moves the generator as decoding would. One memo serves one scenario
    and one channel rule (its owner's: ``heuristics.assignment.replay.TracedReplay``); it
    keeps the most recent entries up to ``max_bytes``.
    """

    def __init__(self, max_bytes: int = 256 * 2**20):
        self.max_bytes, self.n_bytes, self.hits, self.misses = max_bytes, 0, 0, 0
        self._entries: OrderedDict = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    @staticmethod
    def key(problem: "Problem", site: np.ndarray, reals: np.ndarray, uav: np.ndarray | None = None) -> tuple:
        arrays = (problem.link.can_offload, problem.channels, np.asarray(site), np.asarray(reals))
        arrays += () if uav is None else (np.asarray(uav),)
        return (_frozen(problem.rng.bit_generator.state),) + tuple((a.shape, a.dtype.str, a.tobytes()) for a in arrays)

    def get(self, key):
        hit = self._entries.get(key)
        if hit is None:
            self.misses += 1
            return None
        self.hits += 1
        self._entries.move_to_end(key)
        return hit[:2]

    def put(self, key, decision: Decision, state: dict):
        size = 0
        for f in fields(Decision):
            getattr(decision, f.name).flags.writeable = False  # shared by every run that hits it
            size += getattr(decision, f.name).nbytes
        self._entries[key] = (decision, state, size)
        self.n_bytes += size
        while self.n_bytes > self.max_bytes and len(self._entries) > 1:
            self.n_bytes -= self._entries.popitem(last=False)[1][2]


def _frozen(state):
    """A generator state (nested dicts, ints, arrays) as a hashable value."""
    if isinstance(state, dict):
        return tuple((k, _frozen(v)) for k, v in sorted(state.items()))
    if isinstance(state, np.ndarray):
        return (state.dtype.str, state.tobytes())
    return state


@dataclass(frozen=True, eq=False)
class Problem:
    """One batch at one UAV position, as the population heuristics see it.

    ``channels`` is the per-solve random draw (``random_channels``); ``channel_rule``, if
    given, replaces it by a function of the repaired sites (CA). ``rng`` drives the
    random choices of the repair. ``memo`` (``DecodeMemo``), if given, is consulted before
    decoding and filled after.
    """

    scenario: Scenario
    link: Links
    channels: np.ndarray
    rng: np.random.Generator
    channel_rule: ChannelRule | None = None
    memo: DecodeMemo | None = None

    @property
    def n_reals(self) -> int:
        return n_real_genes(self.scenario)

    def decisions(self, site: np.ndarray, reals: np.ndarray, uav: np.ndarray | None = None) -> Decision:
        """Decode and repair a population: the ``2U + 1`` sites ``k`` (P, n) of
        ``model.fleet_sites``, or fractions (P, n, 3) served by the UAVs ``uav`` (P, n)
        (None: UAV 0)."""
        if self.memo is None:
            return self._decode(site, reals, uav)
        key = self.memo.key(self, site, reals, uav)
        hit = self.memo.get(key)
        if hit is not None:
            decision, state = hit
            self.rng.bit_generator.state = state
            return decision
        decision = self._decode(site, reals, uav)
        self.memo.put(key, decision, self.rng.bit_generator.state)
        return decision

    def _decode(self, site: np.ndarray, reals: np.ndarray, uav: np.ndarray | None) -> Decision:
        values = {"channels": np.broadcast_to(self.channels, (len(reals), self.scenario.n_tasks)),
                  **continuous(self.scenario, reals)}
        raw = decision_at_sites(site, values) if np.ndim(site) == 2 else Decision(site=site, uav=uav, **values)
        fix = repair_fractions if raw.partial else repair
        d = fix(self.scenario, self.link, raw, self.rng)
        if self.channel_rule is None:
            return d
        channels = self.channel_rule(self.scenario, offloaded_mask(d.site), d.uav)
        return normalize(self.scenario, replace(d, channels=channels))

    def fitness(self, site: np.ndarray, reals: np.ndarray, uav: np.ndarray | None = None) -> tuple[np.ndarray, Decision]:
        """Objective ``S(q)`` of each repaired candidate (inf if the model finds it infeasible),
        and the repaired population; one ``scored_objective`` call for the whole population."""
        d = self.decisions(site, reals, uav)
        return scored_objective(self.scenario, d, self.link), d
