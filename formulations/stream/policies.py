"""Online policies of a stream (docs/model.md section 11): in epoch e a policy sees the
world, the rates of the task process, the past and epoch e's batch (an ``EpochView``),
never a later batch, and chooses the epoch's action. Each is scored by the model like any
trajectory (``run``: ``J`` of ``formulations.stream.model``), so its regret against the
hindsight optimum is ``J / J* - 1`` and its certified regret ``J / lower_bound - 1``.

- ``stay``: hover at the start ``q0`` for the whole stream;
- ``patrol``: the cheapest flight pattern: in every epoch an action of least ``eps E_fly``,
  the reverse of its last move when that is one (so it flies back and forth). Under
  ``paper`` hovering is free, so it is ``stay``; under ``rotary`` ``P(v_max) < P(0)``, so
  moving costs less than hovering (docs/model.md section 11 has the numbers): its first
  move is the cheapest out of ``q0``, then it flies a diagonal back and forth;
- ``busiest``: one step of a shortest grid path toward the cell of the current batch's
  busiest MD (the mission's target MD, docs/model.md section 7); hover on it, or when the
  batch is empty;
- ``greedy``: the action of least ``S_h,e(next) + eps E_fly`` for the current batch (the
  method solved at the up to 9 next positions);
- ``receding``: greedy's cost plus the least cost of the next ``horizon - 1`` epochs (None:
  the rest of the stream) under the expected load: the batch ``mean_batch`` (one task per MD
  carrying that MD's expected work, ``lam s_mean`` in, ``lam o_mean`` out), priced at every
  cell by the weak-duality bound of its Lagrangian at the budget prices of its relaxation at
  ``q0`` (``global_stop.RegionBounder``: a close proxy of its optimum, a few milliseconds a
  cell), and the flights (a backward dynamic programme over the cells in reach).

Ties go to the first action in the order ``HOVER``, then the moves of ``STEPS``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from formulations.core.deadline import NEVER, Deadline, Expired
from formulations.core.errors import InputError
from formulations.core.model import Scenario, links
from formulations.core.ranges import Range
from formulations.core.result import Stopwatch
from formulations.core.scenario import target_md
from formulations.core.settings import Settings, setting
from formulations.mission.global_stop import GlobalSettings, RegionBounder
from formulations.paths.exact import octile_distances
from formulations.paths.graph import STEPS
from formulations.stream.hindsight import Graph, shift
from formulations.stream.model import HOVER, MAX_EPOCHS, START, Stream, StreamResult, trajectory_result
from formulations.stream.nodes import Nodes

POLICIES = ("stay", "patrol", "busiest", "greedy", "receding")
#: The order in which actions are tried: ties go to the first.
ACTION_ORDER = (HOVER, *range(len(STEPS)))


class EpochView:
    """What a policy sees in epoch ``epoch``: the stream (world, rates, flights), the batch of
    this epoch (``batch``) and its costs at positions of the policy's choice (``costs``)."""

    def __init__(self, stream: Stream, nodes: Nodes, epoch: int):
        self.stream, self.epoch, self._nodes = stream, epoch, nodes

    @property
    def batch(self) -> Scenario:
        return self.stream.batch(self.epoch)

    @property
    def deadline(self) -> Deadline:
        """The deadline of the call (the node solves')."""
        return self._nodes.deadline

    def costs(self, cells) -> list[float]:
        """``S_h,e`` of this epoch's batch at ``cells`` (solved together)."""
        return [v.objective for v in self._nodes.values([(self.epoch, c) for c in cells])]


def first_best(actions, values) -> int:
    """The action of least value, ties to the first of ``ACTION_ORDER``."""
    order = {a: i for i, a in enumerate(ACTION_ORDER)}
    return min(zip(actions, values), key=lambda av: (av[1], order[av[0]]))[0]


def allowed_actions(stream: Stream, cell) -> list[int]:
    mask = stream.allowed(cell)
    return [a for a in ACTION_ORDER if mask[a]]


class Stay:
    """Hover at the start."""

    name = "stay"

    def act(self, view: EpochView, cell) -> int:
        return HOVER


class Patrol:
    """The cheapest flight pattern (module doc): every epoch an action of least flight cost,
    the reverse of the last move when it is one of them (back and forth)."""

    name = "patrol"

    def __init__(self):
        self._last = None

    def act(self, view: EpochView, cell) -> int:
        s = view.stream
        actions = allowed_actions(s, cell)
        flights = [s.flight(cell, a) for a in actions]
        cheapest = [a for a, f in zip(actions, flights) if f == min(flights)]
        back = None if self._last in (None, HOVER) else (self._last + len(STEPS) // 2) % len(STEPS)
        self._last = back if back in cheapest else cheapest[0]
        return self._last


class Busiest:
    """Toward the current batch's busiest MD (module doc)."""

    name = "busiest"

    def __init__(self):
        self._distances = {}

    def act(self, view: EpochView, cell) -> int:
        batch = view.batch
        if batch.n_tasks == 0:
            return HOVER
        goal = tuple(int(v) for v in batch.grid.cell_of(batch.mds[target_md(batch)]))
        if goal not in self._distances:
            self._distances[goal] = octile_distances(batch.grid, [goal])[0]
        dist = self._distances[goal]
        s = view.stream
        actions = allowed_actions(s, cell)
        here = s.start_cell if tuple(cell) == START else tuple(cell)
        if here == goal:
            return HOVER
        return first_best(actions, [dist[s.next_cell(cell, a)] if a != HOVER else dist[here] for a in actions])


class Greedy:
    """The next position of least cost for the current batch plus the flight."""

    name = "greedy"

    def act(self, view: EpochView, cell) -> int:
        s = view.stream
        actions = allowed_actions(s, cell)
        costs = view.costs([s.next_cell(cell, a) for a in actions])
        return first_best(actions, [c + s.flight(cell, a) for c, a in zip(costs, actions)])


def mean_batch(scenario: Scenario) -> Scenario:
    """The expected load (module doc): one task per MD with ``lam s_mean`` input bits,
    ``lam o_mean`` output bits and ``cycles_per_bit`` times the input as work."""
    p = scenario.params
    s = np.full(scenario.K, p.lam * p.s_mean)
    keep = s > 0
    return replace(scenario, task_md=np.arange(scenario.K)[keep], s=s[keep], o=np.full(scenario.K, p.lam * p.o_mean)[keep],
                   c=p.cycles_per_bit * s[keep])


@dataclass(frozen=True, kw_only=True)
class RecedingSettings(Settings):
    """``horizon``: epochs planned at every step, the current one included (None: the rest
    of the stream). It has no time limit of its own: the stream call's limit bounds the policy."""

    horizon: int | None = setting(None, Range(lo=1, hi=MAX_EPOCHS, integer=True), none="the rest of the stream")


class Receding:
    """Greedy's cost plus the expected cost of the next epochs (module doc)."""

    name = "receding"

    def __init__(self, settings: RecedingSettings | None = None):
        self.settings = settings or RecedingSettings()
        self._graph = None

    def _prepare(self, stream: Stream) -> None:
        """The window of the stream, the expected load and its bounder, and the proxy cost
        of every window cell (computed when first needed)."""
        self._graph = Graph(stream)
        self._mean = mean_batch(stream.scenario)
        self._bounder = RegionBounder(self._mean, GlobalSettings(bounds=("dual",)), links(self._mean), NEVER)
        self._proxy = np.full(self._graph.shape, np.nan)
        self._start_proxy = self._bounder.at("dual", links(self._mean))

    def proxy(self, reach: np.ndarray, deadline: Deadline = NEVER) -> np.ndarray:
        """The expected load's cost at the window cells of ``reach`` (inf elsewhere); past
        ``deadline``, ``Expired`` between two cells."""
        g = self._graph
        for wx, wy in np.argwhere(reach & np.isnan(self._proxy)):
            deadline.tick()
            q = self._mean.grid.centre(np.array(g.cell(wx, wy)))
            self._proxy[wx, wy] = self._bounder.at("dual", links(self._mean, q))
        return np.where(reach, self._proxy, np.inf)

    def future(self, stream: Stream, epoch: int, reach: np.ndarray, deadline: Deadline = NEVER) -> tuple[np.ndarray, float]:
        """``V(c)``: the least expected cost of the epochs after ``epoch`` within the horizon,
        from every window cell, and from ``START``."""
        H = stream.epochs
        horizon = H if self.settings.horizon is None else self.settings.horizon
        g, cost = self._graph, self.proxy(reach, deadline)
        V, V_start = np.zeros(g.shape), 0.0
        for _ in range(min(horizon - 1, H - 1 - epoch)):
            ahead = cost + V
            options = [stream.hover_flight + ahead] + [
                np.where(g.mask[:, :, k], shift(ahead, -dx, -dy, np.inf), np.inf) + stream.move_flight[k]
                for k, (dx, dy) in enumerate(STEPS.tolist())]
            starts = [stream.hover_flight + self._start_proxy + V_start] + [
                stream.start_flight[k] + ahead[g.start[0] + STEPS[k, 0], g.start[1] + STEPS[k, 1]] for k in g.start_moves]
            V, V_start = np.min(options, axis=0), min(starts)
        return V, V_start

    def act(self, view: EpochView, cell) -> int:
        s = view.stream
        if self._graph is None or self._graph.stream is not s:
            self._prepare(s)
        actions = allowed_actions(s, cell)
        nxt = [s.next_cell(cell, a) for a in actions]
        costs = view.costs(nxt)
        V, V_start = self.future(s, view.epoch, self._graph.candidates[-1], view.deadline)
        later = [V_start if c == START else V[c[0] - self._graph.x0, c[1] - self._graph.y0] for c in nxt]
        return first_best(actions, [c + s.flight(cell, a) + v for c, a, v in zip(costs, actions, later)])


def make_policy(name: str, settings=None):
    """The policy ``name`` of ``POLICIES`` (``settings``: ``RecedingSettings`` for receding)."""
    if name not in POLICIES:
        raise InputError(f"policy: unknown policy {name!r} (expected one of {', '.join(POLICIES)}, or hindsight)")
    if settings is not None and name != "receding":
        raise InputError(f"policy {name!r} takes no settings")
    return {"stay": Stay, "patrol": Patrol, "busiest": Busiest, "greedy": Greedy}[name]() if name != "receding" \
        else Receding(settings)


def run(stream: Stream, nodes: Nodes, policy, *, callback=None, deadline: Deadline = NEVER) -> StreamResult:
    """The trajectory ``policy`` flies, epoch by epoch, scored by the model; ``callback(epoch)``
    after each epoch. Past ``deadline`` the trajectory so far is reported, hovering for the
    epochs left, with ``J`` None and status ``time_limit``."""
    clock = Stopwatch()
    cells, values, cell = [], [], START
    try:
        for e in range(stream.epochs):
            if deadline.expired():
                break
            nxt = stream.next_cell(cell, policy.act(EpochView(stream, nodes, e), cell))
            values.append(nodes.value(e, nxt))
            cells.append(cell := nxt)
            if callback is not None:
                callback(e)
    except Expired:
        pass
    cut = len(cells) < stream.epochs
    cells += [cell] * (stream.epochs - len(cells))
    return trajectory_result(stream, cells, None if cut else values, nodes=nodes, policy=policy.name,
                             solve_time_s=clock.elapsed(), status="time_limit" if cut else "feasible",
                             message="the time limit cut the stream: the trajectory so far, J unknown" if cut else "")
