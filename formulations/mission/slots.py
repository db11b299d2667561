"""Slots of a mission (docs/model.md sections 6-7): positions ``q(t)``, the links at every
slot, and the staircase breakpoints where the set of MDs that may offload changes.

Slot t puts the UAV at ``q(t)``, the point at arc length ``min(t v_max L, length)`` of the
flown polyline, ``t = 0..T_end``, ``T_end = ceil(length / (v_max L))`` (a partial last
slot is charged as a full one; the last slot is the path's end).

Staircase. Along a path the links change in two ways: continuously (the gains, with the
distances) and by steps, where an MD enters or leaves range (``d_j`` crosses ``R_comm``)
or, under the ``blocked``/``nlos`` link models, where its line of sight is gained or lost.
``SlotLinks.pieces`` cuts ``0..T_end`` at the slots where the step part
(``can_offload``, ``los``) changes, so on every piece only the rates change. The searches
use the pieces as their first intervals (``formulations.mission.search``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from formulations.core.errors import InputError
from formulations.core.model import Links, Scenario, link_table
from formulations.core.deadline import NEVER, Deadline

#: Most slots a mission may have (``T_end``); each slot holds K links.
MAX_SLOTS = 1_000_000
#: Most links (slots x MDs) of one ``link_table`` call: its arrays stay near 30 MB each and
#: a deadline is checked between two calls (K = 100,000: 40 slots a call).
CHUNK_LINKS = 1 << 22


def slot_chunk(scenario: Scenario) -> int:
    """Slots per ``link_table`` call: ``CHUNK_LINKS`` links, at least one slot."""
    return max(1, CHUNK_LINKS // max(scenario.K, 1))


def slot_positions(path, v_max: float, L: float) -> np.ndarray:
    """``q(t)`` for t = 0..T_end: the point at arc length ``min(t v_max L, length)`` of the
    polyline ``path`` (n, 2); ``T_end = ceil(length / (v_max L))`` (0 for a single point)."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    legs = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], legs > 0])
    pts = pts[keep]
    arc = np.concatenate([[0.0], np.cumsum(legs[legs > 0])])
    step = v_max * L
    slots = arc[-1] / step * (1 - 1e-12) if arc[-1] > 0 else 0.0
    if slots > MAX_SLOTS:
        raise InputError(f"mission: the {arc[-1]:.6g} m path takes {slots:.3g} slots of v_max L = {step:.3g} m, "
                         f"more than the maximum {MAX_SLOTS}; raise v_max or L")
    T_end = int(math.ceil(slots))
    s = np.minimum(np.arange(T_end + 1) * step, arc[-1])
    if len(pts) == 1:
        return np.repeat(pts, T_end + 1, axis=0)
    out = np.stack([np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1])], axis=1)
    out[-1] = pts[-1]
    return out


@dataclass(frozen=True, eq=False)
class SlotLinks:
    """``model.links`` at every slot: arrays (T+1, K) of distance, gain, can_offload, los."""

    q: np.ndarray
    gain: np.ndarray
    can: np.ndarray
    distance: np.ndarray
    los: np.ndarray

    @classmethod
    def of(cls, scenario: Scenario, slots: np.ndarray, *, deadline: Deadline = NEVER, chunk: int | None = None) -> "SlotLinks":
        """``link_table`` at every slot, ``chunk`` slots at a time (default ``slot_chunk``), each
        written in place into the (T+1, K) arrays; ``Expired`` once ``deadline`` has passed
        between two chunks (a mission's time limit, ``formulations.core.deadline``)."""
        chunk = chunk or slot_chunk(scenario)
        shape = (len(slots), scenario.K)
        distance, gain = np.empty(shape), np.empty(shape)
        can, los = np.empty(shape, dtype=bool), np.empty(shape, dtype=bool)
        for a in range(0, len(slots), chunk):
            deadline.tick()
            distance[a:a + chunk], gain[a:a + chunk], can[a:a + chunk], los[a:a + chunk] = link_table(
                scenario, slots[a:a + chunk])
        return cls(q=slots, gain=gain, can=can, distance=distance, los=los)

    def optimistic(self, t1: int, t2: int) -> Links:
        """Links no worse than at any slot of [t1, t2]: max gain, offloading if ever allowed."""
        sl = slice(t1, t2 + 1)
        return Links(q=self.q[t1], distance=self.distance[sl].min(axis=0), gain=self.gain[sl].max(axis=0),
                     can_offload=self.can[sl].any(axis=0), los=np.ones(self.gain.shape[1], dtype=bool))

    def breakpoints(self) -> np.ndarray:
        """Slots t >= 1 where ``can_offload`` or ``los`` of some MD differs from slot t - 1
        (an MD enters or leaves range, or gains or loses line of sight)."""
        if len(self.q) < 2 or self.can.shape[1] == 0:
            return np.zeros(0, dtype=np.int64)
        step = np.any(self.can[1:] != self.can[:-1], axis=1) | np.any(self.los[1:] != self.los[:-1], axis=1)
        return np.flatnonzero(step) + 1

    def offload_runs(self) -> np.ndarray:
        """(T+1,) int: for every slot the index of the maximal run of slots with the same
        ``can_offload`` it lies in (a run of one or more pieces: under ``nlos`` a line-of-sight
        change cuts a piece but leaves ``can_offload`` unchanged)."""
        if len(self.q) < 2 or self.can.shape[1] == 0:
            return np.zeros(len(self.q), dtype=np.int64)
        return np.concatenate([[0], np.cumsum(np.any(self.can[1:] != self.can[:-1], axis=1))]).astype(np.int64)

    def pieces(self) -> list[tuple[int, int]]:
        """``[(t1, t2), ...]``: maximal slot intervals covering ``0..T_end`` on which
        ``can_offload`` and ``los`` are constant (module doc: the staircase)."""
        starts = [0, *self.breakpoints().tolist()]
        ends = [s - 1 for s in starts[1:]] + [len(self.q) - 1]
        return list(zip(starts, ends))


def count_pieces(scenario: Scenario, slots: np.ndarray, chunk: int | None = None, *, deadline: Deadline = NEVER) -> int:
    """``len(SlotLinks.of(scenario, slots).pieces())`` without holding the links of every slot
    (``link_table`` on ``chunk`` slots at a time, default ``slot_chunk``; ``Expired`` past
    ``deadline`` between two): 1 plus the slots where ``can_offload`` or ``los`` of some MD changes."""
    chunk = chunk or slot_chunk(scenario)
    count, previous = 1, None
    for a in range(0, len(slots), chunk):
        deadline.tick()
        _, _, can, los = link_table(scenario, slots[a:a + chunk])
        state = np.concatenate([can, los], axis=1)
        if previous is not None:
            state = np.concatenate([previous, state])
        if state.shape[1]:
            count += int(np.count_nonzero(np.any(state[1:] != state[:-1], axis=1)))
        previous = state[-1:]
    return count

