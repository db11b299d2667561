"""A stream's request, resolved once (docs/architecture.md "Requests", docs/interface.md
"stream"): what ``run`` computes.

A stream of ``epochs`` batches (docs/model.md section 11) is asked for one of three answers:
the trajectory an online ``policy`` flies (``policies.POLICIES``), the certified hindsight
optimum (``hindsight``, the default), or the cost of a given ``trajectory`` (one cell per
epoch, None for the start; then the horizon defaults to its length and no policy is
taken). Every node is priced by one assignment method (``assign``, default ``best``; not
``bound_only``) with one seed. ``resolve_stream`` takes the inputs as
``formulations.request`` does (a scenario or its file, options as dicts or ``KEY=VALUE``
texts, a time limit counting from ``started``, ``labels``), for the command line and
``import uavfog`` alike; ``run`` solves the nodes where the caller says (``store``: a node
store a rerun resumes from; ``mapper``: a parallel map, e.g. a Dask cluster's).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from formulations import options as method_options
from formulations.core.deadline import Deadline, earliest
from formulations.core.errors import PARAMETERS, InputError, Labels, named
from formulations.core.jobs import check_jobs
from formulations.core.log import get_logger
from formulations.core.model import Scenario
from formulations.core.result import Stopwatch, replay_seed
from formulations.core.termination import check_time_limit
from formulations.mission.request import serving_method
from formulations.request import method_spec
from formulations.sources import read_scenario
from formulations.stream import hindsight, policies
from formulations.stream.model import Stream, StreamResult, check_epochs, trajectory_array, trajectory_result
from formulations.stream.nodes import Nodes

log = get_logger(__name__)

#: A stream's policies: the online ones and the certified hindsight optimum.
POLICIES = (*policies.POLICIES, "hindsight")


@dataclass(frozen=True, kw_only=True, eq=False)
class StreamRequest:
    """A stream, checked: its batches (``flow``), the policy (None for a given trajectory),
    the given trajectory's cells ``(H, 1, 2)`` (None for a policy), the assignment method
    pricing every node with its settings, the policy's or the search's settings (None for
    the policies without and a given trajectory), the one seed, the node workers and the
    deadline of the whole call."""

    flow: Stream
    policy: str | None
    trajectory: np.ndarray | None
    assign: str
    assign_settings: object
    settings: object
    seed: int
    jobs: int
    deadline: Deadline
    labels: Labels = PARAMETERS

    @property
    def scenario(self) -> Scenario:
        return self.flow.scenario


def resolve_stream(scenario: Scenario | str | Path, epochs: int | None = None, policy: str | None = None, *,
                   trajectory=None, assign: str = "best", assign_options=None, options=None, seed=None,
                   jobs: int = 1, time_limit: float | None = None, started: float | None = None,
                   labels: Labels = PARAMETERS) -> StreamRequest:
    """The request of a stream on ``scenario`` (module doc). ``options`` set the policy's
    (``RecedingSettings``) or the hindsight search's settings (``HindsightSettings``)."""
    deadline = Deadline(check_time_limit(time_limit, labels["time_limit"]), since=started)
    cells, epochs = stream_horizon(trajectory, epochs, policy, labels)
    policy = None if cells is not None else stream_policy(policy, labels["policy"])
    with named(labels["assign"]):
        method_spec("assignment", assign, labels)
    spec = serving_method(assign, labels["assign"])
    check_jobs(jobs, labels["jobs"])
    flow = Stream(read_scenario(scenario, deadline, labels["time_limit"]), epochs)
    if cells is not None:
        with named(labels["trajectory"]):
            flow.actions(cells)
    return StreamRequest(
        flow=flow, policy=policy, trajectory=cells, assign=assign,
        assign_settings=method_options.settings_from(spec, assign_options, labels["assign_options"]),
        settings=stream_settings(policy, options, labels["options"]), seed=replay_seed(seed), jobs=jobs,
        deadline=deadline, labels=labels)


def stream_horizon(trajectory, epochs, policy, labels: Labels = PARAMETERS) -> tuple[np.ndarray | None, int]:
    """The trajectory as cells ``(H, 1, 2)`` (or None) and the horizon H: ``epochs``, or the
    trajectory's length; InputError for neither, a mismatch, or a trajectory with a policy."""
    if trajectory is None:
        if epochs is None:
            raise InputError(f"{labels['epochs']}: give the number of epochs (or a trajectory)")
        return None, check_epochs(epochs, labels["epochs"])
    with named(labels["trajectory"]):
        if policy is not None:
            raise InputError("a given trajectory is scored as it is; it takes no policy")
        if not isinstance(trajectory, (list, tuple, np.ndarray)):
            raise InputError("must be a list of one cell [x, y] (or null for the start) per epoch")
        cells = trajectory_array(trajectory, len(trajectory) if epochs is None else check_epochs(epochs))
    return cells, len(cells)


def stream_policy(policy: str | None, label: str = "policy") -> str:
    """``policy`` (None: ``hindsight``) if it is one of ``POLICIES``, else InputError."""
    policy = policy or "hindsight"
    if policy not in POLICIES:
        raise InputError(f"{label}: unknown policy {policy!r} (expected one of {', '.join(POLICIES)})")
    return policy


def stream_settings(policy: str | None, options, label: str):
    """The settings ``options`` set: ``HindsightSettings`` (hindsight), ``RecedingSettings``
    (receding); the other policies and a given trajectory take none."""
    values = method_options.option_values(options, label)
    cls = {"hindsight": hindsight.HindsightSettings, "receding": policies.RecedingSettings}.get(policy)
    if cls is None:
        if values:
            raise InputError(f"{label}: {'a given trajectory' if policy is None else f'policy {policy!r}'} takes no settings")
        return None
    return method_options.build(cls, values, label)


def run(request: StreamRequest, *, store=None, mapper=None, callback=None) -> StreamResult:
    """Run a stream request: the nodes solved by ``request.jobs`` workers (``mapper``: a
    parallel map instead) and kept in ``store`` when given; ``callback(done)`` after every
    round (nodes solved) or epoch (epochs flown)."""
    flow, policy = request.flow, request.policy
    deadline = stream_deadline(flow, policy, request.settings, request.deadline)
    log.info("stream: %s over %d epochs of %s, assignment %s (%s), seed %s, %d workers, time limit %s",
             "a given trajectory" if policy is None else policy, flow.epochs, request.scenario.preset,
             request.assign, request.assign_settings, request.seed, request.jobs, request.deadline.limit)
    nodes = Nodes(flow, request.assign, settings=request.assign_settings, seed=request.seed, jobs=request.jobs,
                  mapper=mapper, store=store, deadline=deadline)
    if policy is None:
        return _scored(flow, nodes, request.trajectory)
    if policy == "hindsight":
        return hindsight.solve(flow, nodes, settings=request.settings, deadline=deadline,
                               callback=None if callback is None else (lambda search: callback(nodes.n_solved)))
    return policies.run(flow, nodes, policies.make_policy(policy, request.settings), deadline=deadline,
                        callback=None if callback is None else (lambda epoch: callback(epoch + 1)))


def stream_deadline(flow: Stream, policy: str | None, settings, end: Deadline) -> Deadline:
    """The deadline of a stream's node solves and search: ``end`` (the whole call's), for
    ``hindsight`` the earlier of it and its ``termination.time_limit``, less the search's
    finishing work (``hindsight.search_deadline``)."""
    if policy != "hindsight":
        return end
    return hindsight.search_deadline(flow, earliest(end, Deadline(settings.termination.time_limit)))


def _scored(flow: Stream, nodes: Nodes, cells) -> StreamResult:
    """A given trajectory priced by the model (every node solved)."""
    clock = Stopwatch()
    values = nodes.values(list(enumerate(map(tuple, cells[:, 0].tolist()))))
    return trajectory_result(flow, cells, values, nodes=nodes, policy="given", solve_time_s=clock.elapsed())
