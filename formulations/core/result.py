"""The result of solving one batch at one UAV position, shared by every assignment method.

Its fields are those of docs/interface.md's ``solve`` JSON; ``X``, ``F`` and ``exec_time`` are
pymoo-style aliases. ``certified`` re-evaluates a decision with the model: a solver's
status is never trusted alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from formulations.core.model import Decision, Links, Scenario, evaluate

STATUSES = ("optimal", "feasible", "bound", "infeasible", "time_limit", "error")
#: Statuses whose ``objective`` belongs to a returned decision (to be re-certified).
ANSWER_STATUSES = ("optimal", "feasible", "time_limit")


@dataclass(frozen=True, kw_only=True)
class IterationRecord:
    """What a callback sees once per iteration."""

    iteration: int
    best_objective: float
    n_evaluations: int
    elapsed_s: float


@dataclass(frozen=True, kw_only=True, eq=False)
class SolveResult:
    """One method's answer for one batch at one position (docs/interface.md ``solve``)."""

    method: str
    status: str
    objective: float | None
    lower_bound: float | None = None
    decision: Decision | None = None
    iterations: int | None = None
    history: tuple[float, ...] = ()
    solve_time_s: float = 0.0
    seed: int | None = None
    n_evaluations: int = 0
    at: tuple[float, float] | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"unknown status {self.status!r}")

    @property
    def X(self) -> Decision | None:
        return self.decision

    @property
    def F(self) -> float | None:
        return self.objective

    @property
    def exec_time(self) -> float:
        return self.solve_time_s

    def to_json(self) -> dict:
        return {
            "method": self.method,
            "status": self.status,
            "objective": json_number(self.objective),
            "lower_bound": json_number(self.lower_bound),
            "decision": None if self.decision is None else self.decision.to_json(),
            "iterations": self.iterations,
            "history": [json_number(h) for h in self.history],
            "solve_time_s": float(self.solve_time_s),
            "seed": self.seed,
        }


def json_number(v):
    """A float for JSON, or None for a missing or non-finite value (JSON has no inf/nan)."""
    return None if v is None or not np.isfinite(v) else float(v)


def json_value(obj):
    """``obj`` as plain JSON data, the one result-to-JSON path of the project.

    Dicts (keys as strings), lists (from tuples and numpy arrays), strings, bools, ints,
    and every float through ``json_number`` (non-finite -> None); numpy scalars as Python
    ones; an object with ``to_json()`` through it. Anything else is a TypeError.
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.ndarray):
        return json_value(obj.tolist())
    if isinstance(obj, np.generic):
        return json_value(obj.item())
    if isinstance(obj, int):
        return obj
    if isinstance(obj, float):
        return json_number(obj)
    if isinstance(obj, dict):
        return {str(k): json_value(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_value(v) for v in obj]
    if hasattr(obj, "to_json"):
        return json_value(obj.to_json())
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def make_rng(rng) -> tuple[np.random.Generator, int | None]:
    """``np.random.default_rng(rng)`` once, and the integer seed to report (None otherwise)."""
    seed = int(rng) if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) else None
    return np.random.default_rng(rng), seed


def certified(scenario: Scenario, decision: Decision, link: Links) -> tuple[float, bool]:
    """Objective and feasibility of one decision, re-evaluated by the model."""
    ev = evaluate(scenario, decision, link=link)
    return float(ev.objective), bool(ev.feasible)


class Stopwatch:
    """Wall time since construction, for ``solve_time_s`` and iteration records."""

    def __init__(self):
        self._t0 = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self._t0


Callback = Callable[[IterationRecord], None]
