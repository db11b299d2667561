"""The ``horizon`` kind (docs/bench.md "Horizon"): a stream of H batches (docs/model.md
section 11) and the trajectory that serves them.

- Scenario: the recipe's (``instances.build_scenario``: epoch 0's batch, the file the
  instance's ``sha256`` hashes) and its stream of ``recipe["epochs"]`` batches
  (``formulations.stream.model.Stream``: epoch e's batch from the scenario's seed and e).
- Answer: ``{"trajectory": [cell, ...]}``, one entry per epoch: the cell ``[x, y]`` the UAV
  is in during that epoch (0-based), or null or ``[]`` for the UAV start ``q0``; each entry
  one allowed move (or a hover) from the one before, the first from ``q0`` (a move from
  ``q0`` is one from the cell it lies in; that cell's centre is not ``q0``).
- Value: ``J = sum_e [S_e(q_e) + eps E_fly(e)]``, each epoch's batch priced by ``best``
  with seed ``CERT_SEED`` at the answer's cell (``formulations.stream.nodes.Nodes``), the
  same prices the certificate's search uses, so the certificate's trajectory rescores to
  its value exactly. The answer is a trajectory only: its assignments are the model's.
- Certificate: the certified hindsight optimum (``formulations.stream.hindsight``): ``J*``,
  its trajectory and the proven ``lower_bound`` (``bound_source`` ``hindsight``), with the
  search's status and the nodes it solved; ``verify --deep`` re-runs the search.
"""

from __future__ import annotations

import json
from pathlib import Path

from compare.benchset import SOLVED_GAP
from compare.benchset.answers import Verdict, invalid
from compare.benchset.instances import Instance, build_scenario
from formulations.core import scenario as scenario_io
from formulations.core.errors import InputError
from formulations.core.result import relative_gap
from formulations.stream import hindsight
from formulations.stream.model import START, Stream, trajectory_array, trajectory_result
from formulations.stream.nodes import Nodes

#: What prices every epoch's batch, in the answers and in the certificates.
CERT_ASSIGN = "best"
CERT_SEED = 0
#: The ``format`` of an exported horizon instance's scenario file.
EXPORT_FORMAT = "uavfog-bench-horizon/1"


def stream_of(inst: Instance, scenario=None) -> Stream:
    """The instance's stream (``scenario``: its epoch-0 scenario when the caller has it)."""
    return Stream(scenario if scenario is not None else build_scenario(inst.recipe), inst.recipe["epochs"])


def priced(stream: Stream) -> Nodes:
    """The node prices of the answers and the certificates (module doc)."""
    return Nodes(stream, CERT_ASSIGN, seed=CERT_SEED)


def judge_horizon(inst: Instance, answer: dict, scenario=None) -> Verdict:
    """A trajectory's ``J`` (module doc); malformed when it is not one cell (or null) per
    epoch, infeasible when an epoch's cell is blocked or not one move from the last."""
    if "trajectory" not in answer:
        return invalid("malformed: trajectory: missing field (one cell [x, y], or null for the UAV start, per epoch)")
    raw = answer["trajectory"]
    stream = stream_of(inst, scenario)
    cells = trajectory_array([None if c == [] else c for c in raw] if isinstance(raw, list) else raw, stream.epochs)
    try:
        stream.actions(cells)
    except InputError as exc:
        return invalid(f"infeasible: {exc}")
    nodes = priced(stream)
    values = nodes.values(list(enumerate(map(tuple, cells[:, 0].tolist()))))
    res = trajectory_result(stream, cells, values, nodes=nodes, policy="given", solve_time_s=0.0)
    return Verdict(objective=float(res.J), feasible=True)


def certify_horizon(inst: Instance) -> dict:
    """The hindsight optimum's certificate (module doc)."""
    stream = stream_of(inst)
    res = hindsight.solve(stream, priced(stream))
    gap = relative_gap(res.J, res.lower_bound)
    return {
        "value": float(res.J), "trajectory": cells_of(res.cells),
        "bound": float(res.lower_bound), "bound_source": "hindsight",
        "proof": {"procedure": "stream.hindsight", "status": res.status, "assign": CERT_ASSIGN, "seed": CERT_SEED,
                  "nodes_solved": res.n_solved, "nodes_reachable": res.n_reachable},
        "gap": gap, "solved": bool(res.status == "optimal" and gap <= SOLVED_GAP),
    }


def cells_of(cells) -> list:
    """A trajectory array ``(H, 1, 2)`` as the answer's list (null for ``START``)."""
    return [None if tuple(c) == START else [int(v) for v in c] for c in cells[:, 0].tolist()]


def deep_horizon(inst: Instance) -> float:
    """The lower bound of the hindsight search re-run (``verify --deep``)."""
    stream = stream_of(inst)
    return float(hindsight.solve(stream, priced(stream)).lower_bound)


def export_horizon(inst: Instance, data: bytes, out: Path) -> None:
    """``scenarios/<id>.json``: ``{"format", "epochs", "epoch_s", "batches"}`` naming one
    ``uavfog-scenario/1`` file per epoch, ``batches/<id>/epoch-<e>.json`` (byte for byte
    what ``uavfog scenario --epoch e`` writes; epoch 0's is ``data``, the hashed file)."""
    stream = stream_of(inst)
    folder = out / "batches" / inst.id
    folder.mkdir(parents=True, exist_ok=True)
    names = []
    for e in range(stream.epochs):
        name = f"batches/{inst.id}/epoch-{e:03d}.json"
        (out / name).write_bytes(data if e == 0 else scenario_io.dumps(stream.batch(e)).encode())
        names.append(name)
    head = {"format": EXPORT_FORMAT, "epochs": stream.epochs, "epoch_s": stream.epoch_s, "batches": names}
    (out / "scenarios" / f"{inst.id}.json").write_text(json.dumps(head) + "\n")
