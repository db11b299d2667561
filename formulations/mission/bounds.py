"""Certified lower bounds on ``S*`` over an interval of slots (docs/tdo.md "Interval bound").

For slots I = [t1, t2] let ``g+_j = max_{t in I} g_j(q(t))`` and
``can+_j = OR_{t in I} can_offload_j(q(t))``, from ``model.links`` at every slot
(``SlotLinks.optimistic``; exact, including the blocked/NLoS link models). Every delay and
energy of docs/model.md section 4 is non-increasing in the gain (rates grow with it) and
allowing more offloading only enlarges the feasible set, so the optimum with these
optimistic links ``B(I)`` satisfies ``B(I) <= S*(q(t))`` for every t in I, and so does any
lower bound on ``B(I)``. Three such bounds, by kind:

- ``cheap`` (no solver): per task the minimum over allowed sites of the site cost with the
  budgets and the per-MD sharing dropped and every continuous variable at its most
  favourable value: channels at ``C_max``; delay at the largest powers, energy at the
  smallest (delay falls and energy rises with p, p^U); f_j and f^U on ``n_levels`` boxes
  ``[f_k, f_k+1]`` where cost >= delay(f_k+1) + eps energy(f_k) (delay falls, energy rises
  with f). All costs come from ``model.site_costs``.
- ``dual``: the weak-duality value of ``formulations.assignment.percell.lagrangian``
  (budgets priced by multipliers lam, mu >= 0; valid for any of them) at the optimistic
  links, the larger of its values at (0, 0) and at the multipliers of the relaxation of
  the whole path.
- ``relax``: the certified bound of ``formulations.assignment.relax.relaxation`` at the
  optimistic links (one convex solve per interval).

All carry a relative safety margin against float rounding. A bound valid on I is valid on
every sub-interval, so a child interval inherits its parent's bound.
"""

from __future__ import annotations

import numpy as np

from formulations.assignment import percell, relax
from formulations.core.model import Decision, Links, Scenario, site_costs
from formulations.core.deadline import NEVER, Deadline, Expired, OutOfTime
from formulations.core.ranges import Range
from formulations.core.settings import Rule, setting
from formulations.core.termination import with_time_limit
from formulations.mission.slots import SlotLinks

#: Relative safety margin subtracted from the cheap bound (float rounding of ~n sums).
SAFETY = 1e-9
BOUNDS = ("cheap", "dual", "relax")


def bounds_setting(default: tuple[str, ...]):
    """The stop searches' ``bounds``: which interval bounds, in order."""
    return setting(default, rules=(Rule(f"a non-empty tuple of {' | '.join(BOUNDS)}", lambda s: isinstance(s.bounds, tuple)
                                        and bool(s.bounds) and all(b in BOUNDS for b in s.bounds)),))


def levels_setting(default: int, lowest: int):
    """A stop search's ``n_levels`` (cheap bound: frequency boxes, ``lowest`` 1) or
    ``n_dual_levels`` (dual bound: channel levels, ``lowest`` 2); each level costs memory
    per task."""
    return setting(default, Range(lo=lowest, hi=10_000, integer=True), scales="genes")


def cheap_bound(scenario: Scenario, link: Links, n_levels: int = 64) -> float:
    """Lower bound on S* at ``link`` without a solver (module doc, ``cheap``).

    Per task: ``min_site min_k [D(hi_k) + eps E(lo_k)]`` (``cheap_site_costs``), summed over
    tasks.
    """
    if scenario.n_tasks == 0:
        return 0.0
    best = np.min(cheap_site_costs(scenario, link, n_levels), axis=1)
    total = float(np.sum(best))
    return total - SAFETY * abs(total)


def cheap_site_costs(scenario: Scenario, link: Links, n_levels: int = 64) -> np.ndarray:
    """(n, 3): per task and site (MD, UAV, DC) ``min_k [D(hi_k) + eps E(lo_k)]`` with
    decisions ``hi_k`` (C_max, p and p^U at their maxima, frequencies f_{k+1}) and ``lo_k``
    (C_max, powers at their minima, frequencies f_k); inf at the sites one UAV's ``link``
    forbids. Each entry is a lower bound on the task's cost at that site (module doc)."""
    p = scenario.params
    n, K = scenario.n_tasks, scenario.K
    f_md = np.linspace(p.f_md_min, p.f_md_max, n_levels + 1)
    f_uav = np.linspace(p.f_uav_min, p.f_uav_max, n_levels + 1)

    def decision(k, power):
        m = len(k)
        return Decision(
            site=np.zeros((m, n), dtype=np.int64), channels=np.full((m, n), p.C_max),
            p_md=np.full((m, K), p.p_md_max if power == "max" else p.p_md_min),
            f_md=np.repeat(f_md[k][:, None], K, axis=1),
            p_uav=np.full((m, n), p.p_uav_max if power == "max" else p.p_uav_min),
            f_uav=np.repeat(f_uav[k][:, None], n, axis=1),
        )

    hi = site_costs(scenario, decision(np.arange(1, n_levels + 1), "max"), link)
    lo = site_costs(scenario, decision(np.arange(n_levels), "min"), link)
    per = np.min(hi.delay + p.eps * lo.energy, axis=0)  # (n, 3)
    can = link.can_offload[scenario.task_md]
    per[~can, 1:] = np.inf
    return per


def relaxation_within(scenario: Scenario, link: Links, deadline: Deadline = NEVER) -> relax.Relaxation:
    """``relax.relaxation`` at ``link`` with the time left before ``deadline`` as its limit (its
    bound is valid at whatever multipliers it reached); ``Expired`` when the time left cannot
    hold its set-up (``OutOfTime``)."""
    left = deadline.remaining()
    try:
        return relax.relaxation(scenario, link, None if left is None else with_time_limit(relax.RelaxSettings(), max(left, 1e-3)))
    except OutOfTime:
        raise Expired from None


class Bounder:
    """Interval bounds on S* (module doc) by kind, counted in ``counts``.

    ``dual`` evaluates ``percell.lagrangian`` at the optimistic links (``n_dual_levels``
    channel levels) at multipliers (0, 0) and at those of the relaxation of the whole path
    (one convex solve, computed on first use; skipped when the budgets' price there is
    negligible, below 1e-6 of the bound). Every bound first checks ``deadline``
    (``Expired`` once it has passed); its relaxations get the time left as their limit
    (``relaxation_within``).
    """

    def __init__(self, scenario: Scenario, slot_links: SlotLinks, *, kinds=("cheap", "dual"),
                 n_levels: int = 64, n_dual_levels: int = 100, deadline: Deadline = NEVER):
        if not kinds or any(k not in BOUNDS for k in kinds):
            raise ValueError(f"bounds must be a non-empty tuple of {BOUNDS}, got {kinds!r}")
        self.scenario, self.slot_links = scenario, slot_links
        self.n_levels, self.n_dual_levels = n_levels, n_dual_levels
        self.counts = {k: 0 for k in kinds}
        self._multipliers = None
        self.deadline = deadline

    def __call__(self, kind: str, t1: int, t2: int) -> float:
        """A lower bound of kind ``kind`` on ``S*(q(t))`` for every t in [t1, t2]."""
        self.deadline.tick()
        self.counts[kind] += 1
        return self.at(kind, self.slot_links.optimistic(t1, t2))

    def at(self, kind: str, link: Links) -> float:
        """A lower bound of kind ``kind`` on the optimum with links ``link``."""
        if kind == "cheap":
            return cheap_bound(self.scenario, link, self.n_levels)
        if kind == "relax":
            return relaxation_within(self.scenario, link, self.deadline).bound.value
        pt = percell.per_task(self.scenario, link, self.n_dual_levels)
        return max(percell.lagrangian(self.scenario, pt, lam, mu).value for lam, mu in self.multipliers())

    def multipliers(self) -> list[tuple[float, float]]:
        if self._multipliers is None:
            sl = self.slot_links
            root = relaxation_within(self.scenario, sl.optimistic(0, len(sl.q) - 1), self.deadline).bound
            p = self.scenario.params
            priced = root.lam * p.N_c + root.mu * p.F_U > 1e-6 * abs(root.value)
            self._multipliers = [(0.0, 0.0)] + ([(root.lam, root.mu)] if priced else [])
        return self._multipliers
