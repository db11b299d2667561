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
"""

from __future__ import annotations

import heapq
import math

from formulations.core.deadline import Expired


class BestFirst:
    """The loop (module doc). A subclass sets ``settings``, ``deadline`` and ``best`` (the
    incumbent key) and provides ``ell``, ``is_leaf``, ``solve_leaf``, ``children`` and
    ``bounded``; ``solved`` maps a solved index to ``(L, result, S, lb)``."""

    def __init__(self):
        self.solved: dict = {}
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

    def run(self) -> bool:
        """Search until done (True) or out of time (False: the deadline passed, or a solve
        or a bound raised ``Expired``)."""
        try:
            self._loop()
        except Expired:
            return False
        return True

    def _loop(self) -> None:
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
                self._explore(item)
            except Expired:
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
