"""The batch cost of a stream at its nodes: ``S_h,e(q)`` for an epoch e and a position q
(docs/model.md section 11).

A node is solved at most once: the registered assignment method h runs on epoch e's batch
at q with the same seed at every node (``tdo.SlotSolver``), so a seeded method is a
function of the node and every user of a ``Nodes`` (the hindsight search, the online
policies, the environment) sees the same number at the same node. Its objective is
re-evaluated by the model (``certified_objective``: +inf for an infeasible answer); its
``lower_bound`` is the method's proven bound on ``S*_e(q)`` (-inf without one).

Missing nodes are solved together: in this process (``jobs = 1``), on ``jobs`` joblib
processes, or by any ``mapper(function, items) -> results`` (e.g. a Dask client's,
``compare.sweep.DaskMap``), in the order asked, so the values never depend on the
workers. A ``store`` (an object with ``load(keys) -> {key: dict}`` and ``save(key,
inputs, dict)``, e.g. ``compare.store.NodeStore``) keeps solved nodes across runs,
keyed by the SHA-256 of the scenario file, the epoch, the position, the method, its full
settings and the seed; a solve the time limit cut is not kept. A solve past the deadline
raises ``formulations.core.deadline.Expired`` (at its start, or at the method's next
progress callback).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, is_dataclass

from formulations.core.deadline import NEVER, Deadline
from formulations.core.result import json_value
from formulations.core.scenario import content_hash
from formulations.mission.search import certified_objective
from formulations.mission.tdo import SlotSolver, slot_solver
from formulations.stream.model import Stream


@dataclass(frozen=True)
class NodeValue:
    """One node: the method's ``objective`` (model-certified), its proven ``lower_bound``,
    its ``status``, the relaxation's budget prices ``lam``, ``mu`` (nan without them), and the
    solve's wall and CPU seconds (of the process that solved it)."""

    objective: float
    lower_bound: float
    status: str
    lam: float = math.nan
    mu: float = math.nan
    solve_time_s: float = 0.0
    cpu_s: float = 0.0

    def to_json(self) -> dict:
        return {"objective": self.objective, "lower_bound": self.lower_bound, "status": self.status,
                "lam": self.lam, "mu": self.mu, "solve_time_s": self.solve_time_s, "cpu_s": self.cpu_s}

    @classmethod
    def from_json(cls, obj: dict) -> "NodeValue":
        def number(v, missing):
            return missing if v is None else float(v)
        return cls(objective=number(obj["objective"], math.inf), lower_bound=number(obj["lower_bound"], -math.inf),
                   status=obj["status"], lam=number(obj["lam"], math.nan), mu=number(obj["mu"], math.nan),
                   solve_time_s=number(obj.get("solve_time_s"), 0.0), cpu_s=number(obj.get("cpu_s"), 0.0))


def solve_node(solve_at: SlotSolver, q) -> NodeValue:
    """One node (module doc); picklable for worker processes. Past the solver's deadline it
    raises ``Expired`` before any work (a worker that starts, or reaches a queued node, after
    the deadline spends nothing on it)."""
    solve_at.deadline.tick()
    cpu = time.process_time()
    res = solve_at(q)
    lb = res.lower_bound if res.lower_bound is not None and math.isfinite(res.lower_bound) else -math.inf
    info = res.info or {}
    return NodeValue(objective=float(certified_objective(solve_at.scenario, res, q)), lower_bound=float(lb),
                     status=res.status, lam=float(info.get("relax_lam", math.nan)), mu=float(info.get("relax_mu", math.nan)),
                     solve_time_s=float(res.solve_time_s), cpu_s=time.process_time() - cpu)


class Nodes:
    """``S_h,e(q)`` of a stream's nodes (module doc). ``values(nodes)`` for a list of
    ``(epoch, cell)`` pairs (``cell`` a position of ``formulations.stream.model``), solving
    the missing ones; ``n_solved`` counts the nodes known, ``n_loaded`` those of them read
    from the store."""

    def __init__(self, stream: Stream, assign: str = "best", *, settings=None, seed: int, jobs: int = 1,
                 mapper=None, store=None, deadline: Deadline = NEVER):
        self.stream, self.assign, self.settings, self.seed = stream, assign, settings, int(seed)
        self.jobs, self.mapper, self.store, self.deadline = jobs, mapper, store, deadline
        self.known: dict[tuple, NodeValue] = {}
        self.n_loaded = 0
        self._solvers: dict[int, SlotSolver] = {}
        self._identity = None

    @property
    def n_solved(self) -> int:
        return len(self.known)

    def value(self, epoch: int, cell) -> NodeValue:
        return self.values([(epoch, cell)])[0]

    def values(self, nodes) -> list[NodeValue]:
        """The values of ``nodes`` in their order, solving the missing ones together."""
        nodes = [(int(e), tuple(int(v) for v in c)) for e, c in nodes]
        missing = list(dict.fromkeys(n for n in nodes if n not in self.known))
        if missing and self.store is not None:
            missing = self._load(missing)
        if missing:
            self._solve(missing)
        return [self.known[n] for n in nodes]

    def solver(self, epoch: int) -> SlotSolver:
        """The method at epoch ``epoch``'s batch, seeded, within the deadline."""
        if epoch not in self._solvers:
            self._solvers[epoch] = slot_solver(self.assign, self.stream.batch(epoch), settings=self.settings,
                                               seed=self.seed, deadline=self.deadline)
        return self._solvers[epoch]

    def _solve(self, missing: list[tuple]) -> None:
        jobs = [(self.solver(e), self.stream.position(c)) for e, c in missing]
        for node, value in zip(missing, self._map(jobs)):
            self.known[node] = value
            if self.store is not None and value.status != "time_limit":
                self.store.save(self.key(node), self.key_inputs(node), value.to_json())

    def _map(self, jobs: list) -> list[NodeValue]:
        if self.mapper is not None:
            return list(self.mapper(solve_node, jobs))
        if self.jobs == 1 or len(jobs) == 1:
            return [solve_node(*job) for job in jobs]
        from joblib import Parallel, delayed

        return Parallel(n_jobs=min(self.jobs, len(jobs)))(delayed(solve_node)(*job) for job in jobs)

    def _load(self, missing: list[tuple]) -> list[tuple]:
        keys = {self.key(n): n for n in missing}
        for key, obj in self.store.load(list(keys)).items():
            self.known[keys[key]] = NodeValue.from_json(obj)
            self.n_loaded += 1
        return [n for n in missing if n not in self.known]

    def key_inputs(self, node: tuple) -> dict:
        """What a node's value is a function of (module doc): the method's full settings,
        its defaults included."""
        if self._identity is None:
            settings = self.settings
            if settings is None and self.solver(0).spec_settings is not None:
                settings = self.solver(0).spec_settings()
            self._identity = {"scenario_hash": content_hash(self.stream.scenario), "assign": self.assign,
                              "settings": json_value(asdict(settings)) if is_dataclass(settings) else None,
                              "seed": self.seed}
        return {**self._identity, "epoch": node[0], "cell": list(node[1])}

    def key(self, node: tuple) -> str:
        text = json.dumps(self.key_inputs(node), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()
