"""The best-first branch-and-bound loop the two global searches share (``global_stop``
over regions of one UAV's cells, ``fleet_stop`` over products of the fleet's nodes; the
proofs are in their module docs).

An *item* has ``bound`` (on ``S*``), ``level`` (the index in ``settings.bounds`` of the
strongest bound computed for it) and ``first`` (the least key index of what it holds).
The queue is ordered by ``(ell, first)``, ``ell`` the item's bound on ``L``; an item is
discarded when ``ell > L_inc``, or ``ell >= L_inc`` and ``first > i_inc`` (the incumbent
key ``(L_inc, i_inc)``), tightened by the next bound kind while there is one, solved when it
is a leaf, else split. The loop stops when the least ``ell`` left exceeds ``L_inc``; out of
time (``Expired``), the item being explored counts as left, so ``lower_bound`` stays valid.
An *iteration* is one item explored (its bound tightened, its leaf solved or its children
bounded); ``settings.termination.max_iterations`` stops the loop before the item that would
exceed it, which then counts as left: a cut that depends on the work done, not on the
clock, so the same call gives the same answer and bound on any machine.
"""

from __future__ import annotations

import heapq
import math

from formulations.core.deadline import Expired


class BudgetSpent(Exception):
    """The loop's iteration budget (``termination.max_iterations``) is spent."""


class BestFirst:
    """The loop (module doc). A subclass sets ``settings``, ``deadline`` and ``best`` (the
    incumbent key) and provides ``ell``, ``is_leaf``, ``solve_leaf``, ``children`` and
    ``bounded``; ``solved`` maps a solved index to ``(L, result, S, lb)``; ``n_iterations``
    counts the items explored."""

    def __init__(self):
        self.solved: dict = {}
        self.n_iterations = 0
        self.lower = math.inf  # least bound of the items discarded
        self.pushed = 0  # heap tie-breaker after (ell, first)
        self.heap: list = []

    def push(self, item) -> None:
        self.pushed += 1
        heapq.heappush(self.heap, (self.ell(item), item.first, self.pushed, item))

    def discard(self, ell: float, first) -> bool:
        L_inc, i_inc = self.best
        return ell > L_inc or (ell >= L_inc and first > i_inc)

    def push_root(self, root) -> None:
        """Queue the root, bounded when its first bound fits the time left (else the loop
        bounds it, or stops)."""
        try:
            root = self.bounded(root, 0)
        except Expired:
            pass
        self.push(root)

    def run(self) -> str | None:
        """Search until done (None) or stopped: ``time_limit`` (the deadline passed, or a
        solve or a bound raised ``Expired``) or ``max_iterations`` (the budget is spent)."""
        try:
            self._loop()
        except Expired:
            return "time_limit"
        except BudgetSpent:
            return "max_iterations"
        return None

    def _loop(self) -> None:
        budget = self.settings.termination.max_iterations
        while self.heap:
            if self.deadline.expired():
                raise Expired
            ell, first, _, item = heapq.heappop(self.heap)
            if self.discard(ell, first):
                self.lower = min(self.lower, ell)
                if ell > self.best[0]:
                    break  # every item left has a bound >= ell
                continue
            try:
                if budget is not None and self.n_iterations >= budget:
                    raise BudgetSpent
                self.n_iterations += 1
                self._explore(item)
            except (Expired, BudgetSpent):
                self.lower = min(self.lower, ell)  # the item is left (in part): its bound still covers it
                raise

    def _explore(self, item) -> None:
        """Tighten ``item``'s bound, solve it (a leaf) or bound and queue its children, each
        after a look at the deadline."""
        if item.level + 1 < len(self.settings.bounds):
            self.push(self.bounded(item, item.level + 1))
        elif self.is_leaf(item):
            self.solve_leaf(item)
        else:
            for child in self.children(item):
                self.deadline.tick()
                self.push(self.bounded(child, 0))

    def lower_bound(self) -> float:
        """The least of the bounds discarded or left and the solved indices' ``lb``."""
        left = min((e[0] for e in self.heap), default=math.inf)
        return min(self.lower, left, min((v[3] for v in self.solved.values()), default=math.inf))
