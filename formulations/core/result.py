"""The result protocol shared by every answer, and the result of one assignment solve.

``Result`` is the one base of every result class (``SolveResult`` here, ``PathResult`` in
``formulations.paths.graph``, the mission results): a ``status`` from the one list
``STATUSES``, a ``message`` saying why in words (as scipy's ``OptimizeResult.message``;
the status's meaning when the method gives none) and ``to_json`` written once, over the
class's ``JSON_FIELDS``; every JSON key is also an attribute of the object, with the same
value (``result.t_stop`` is ``result.to_json()["t_stop"]`` before JSON conversion). ``SolveResult``'s fields are those of docs/interface.md's
``solve`` JSON; ``X``, ``F`` and ``exec_time`` are pymoo-style aliases. ``certified``
re-evaluates a decision with the model: a solver's status is never trusted alone.
"""

from __future__ import annotations

import math
import operator
import time
from dataclasses import dataclass, field
from typing import Callable, ClassVar

import numpy as np

from formulations.core.model import Decision, Links, Scenario, evaluate, uav_budget_use

#: Every status a result may have, with its meaning (the default ``message``).
STATUS_MEANINGS = {
    "optimal": "proven optimal (certified gap within tolerance)",
    "feasible": "a feasible answer, not proven optimal",
    "bound": "a proven lower bound, no decision",
    "infeasible": "no feasible answer exists",
    "time_limit": "the time limit stopped the method (the best answer found by then, if any)",
    "iteration_limit": "the iteration budget ended without an answer",
    "error": "the method failed (see the message)",
}
STATUSES = tuple(STATUS_MEANINGS)
#: Statuses whose ``objective`` belongs to a returned decision (to be re-certified).
ANSWER_STATUSES = ("optimal", "feasible", "time_limit")
#: The certified relative gap within which an answer may have status ``optimal``, whatever a
#: method's settings say (docs/interface.md section 4; ``within_tolerance``).
OPTIMALITY_TOLERANCE = 1e-3


def relative_gap(objective: float, lower_bound: float) -> float:
    """``(objective - lower_bound) / lower_bound``; 0 when the objective is not above the
    bound (equal, as for an empty batch), inf when it is and the bound is ``<= 0``."""
    if objective <= lower_bound:
        return 0.0
    return (objective - lower_bound) / lower_bound if lower_bound > 0 else math.inf


def within_tolerance(objective: float | None, lower_bound: float | None) -> bool:
    """Whether ``lower_bound`` certifies ``objective`` as optimal: ``(objective -
    lower_bound) / lower_bound <= OPTIMALITY_TOLERANCE`` for a positive bound; for a bound
    ``<= 0`` (a relative gap is undefined there) the absolute rule ``objective <=
    lower_bound``, the relative rule's limit as the bound falls to 0, so a weaker bound never
    certifies more. False without both numbers or for a non-finite one."""
    return not optimality_shortfall(objective, lower_bound)


def optimality_shortfall(objective: float | None, lower_bound: float | None,
                         optimality_gap: float = OPTIMALITY_TOLERANCE) -> str:
    """Why ``lower_bound`` does not certify ``objective`` as optimal, in words; "" when it
    does: within ``OPTIMALITY_TOLERANCE`` (the rule of ``within_tolerance``) and within a
    method's own ``optimality_gap``, which can tighten the tolerance but never loosen it."""
    if objective is None or lower_bound is None:
        return "an objective and a lower bound are both needed to certify it"
    if not (math.isfinite(objective) and math.isfinite(lower_bound)):
        return f"objective {objective!r} and lower bound {lower_bound!r} are not both finite"
    gap = relative_gap(objective, lower_bound)
    if gap > OPTIMALITY_TOLERANCE and lower_bound <= 0:
        return f"a lower bound {lower_bound:.9g} <= 0 certifies only an objective at or below it, not {objective:.9g}"
    if gap > OPTIMALITY_TOLERANCE:
        return (f"the certified gap {gap:.3g} (objective {objective:.9g}, lower bound {lower_bound:.9g}) exceeds the "
                f"tolerance {OPTIMALITY_TOLERANCE:g}")
    if gap > optimality_gap:
        return f"the certified gap {gap:.3g} exceeds optimality_gap {optimality_gap:g}"
    return ""


def certified_status(objective: float | None, lower_bound: float | None,
                     optimality_gap: float = OPTIMALITY_TOLERANCE) -> tuple[str, str]:
    """``("optimal", "")`` when ``lower_bound`` certifies ``objective`` (``optimality_shortfall``
    is empty), else ``("feasible", "not proven optimal: <why>")``: a status and its message."""
    why = optimality_shortfall(objective, lower_bound, optimality_gap)
    return ("feasible", f"not proven optimal: {why}") if why else ("optimal", "")


def check_status(status: str) -> str:
    """``status`` if it is one of ``STATUSES``, else a ValueError naming the valid ones."""
    if status not in STATUS_MEANINGS:
        raise ValueError(f"unknown status {status!r}: expected one of {', '.join(STATUSES)}")
    return status


@dataclass(frozen=True, kw_only=True, eq=False)
class Result:
    """Base of every result: ``status`` checked against ``STATUSES``, ``message`` (why, in
    words; defaults to the status's meaning) and ``to_json``.

    A subclass lists its JSON object in ``JSON_FIELDS``: an attribute name, or a pair
    ``(json_key, attribute)`` where the key differs (the attribute may be dotted,
    ``"stop_result.t_stop"``); properties count as attributes. Each value goes through
    ``json_value`` (non-finite floats -> null, arrays -> lists). The key of a pair becomes a
    read-only property of the class giving that attribute, so the Python object answers to
    every name of its JSON; a pair whose key the class already uses for something else is a
    TypeError when the class is defined.
    """

    status: str
    message: str = ""

    JSON_FIELDS: ClassVar[tuple] = ("status", "message")

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        for key, attr in json_pairs(cls.JSON_FIELDS):
            if key == attr:
                continue
            if key in vars(cls) or key in vars(cls).get("__annotations__", {}):
                raise TypeError(f"{cls.__name__}.JSON_FIELDS: the key {key!r} names {attr!r}, but "
                                f"{cls.__name__}.{key} is another attribute")
            setattr(cls, key, property(operator.attrgetter(attr), doc=f"``{attr}`` (the JSON key ``{key}``)."))

    def __post_init__(self):
        check_status(self.status)
        if not self.message:
            object.__setattr__(self, "message", STATUS_MEANINGS[self.status])

    def to_json(self) -> dict:
        """The result's JSON object (docs/interface.md), plain Python types."""
        return {key: json_value(operator.attrgetter(attr)(self)) for key, attr in json_pairs(self.JSON_FIELDS)}


def json_pairs(fields: tuple) -> list[tuple[str, str]]:
    """``JSON_FIELDS`` as ``(json_key, attribute)`` pairs."""
    return [f if isinstance(f, tuple) else (f, f) for f in fields]


@dataclass(frozen=True, kw_only=True)
class IterationRecord:
    """What a callback sees once per iteration."""

    iteration: int
    best_objective: float
    n_evaluations: int
    elapsed_s: float


@dataclass(frozen=True, kw_only=True, eq=False)
class SolveResult(Result):
    """One method's answer for one batch at one position, or a fleet's positions ``at``
    (docs/interface.md ``solve``). ``channels_used`` and ``cpu_used``: each UAV's budget use
    by the decision (``model.budget_use``; the UAVs are those of ``at``)."""

    method: str
    objective: float | None
    lower_bound: float | None = None
    decision: Decision | None = None
    iterations: int | None = None
    history: tuple[float, ...] = ()
    solve_time_s: float = 0.0
    seed: int | None = None
    n_evaluations: int = 0
    at: tuple | None = None
    info: dict = field(default_factory=dict)

    JSON_FIELDS: ClassVar[tuple] = ("method", "status", "message", "objective", "lower_bound", "decision",
                                    "iterations", "history", "solve_time_s", "seed", "channels_used", "cpu_used")

    @property
    def channels_used(self) -> list[float] | None:
        """Each UAV's channels (None without a decision)."""
        return self._budget_use(0)

    @property
    def cpu_used(self) -> list[float] | None:
        """Each UAV's CPU frequencies, Hz (None without a decision)."""
        return self._budget_use(1)

    def _budget_use(self, which: int) -> list[float] | None:
        if self.decision is None:
            return None
        n_uav = 1 if self.at is None or np.ndim(self.at) == 1 else len(self.at)
        return uav_budget_use(self.decision, n_uav)[which].tolist()

    @property
    def X(self) -> Decision | None:
        return self.decision

    @property
    def F(self) -> float | None:
        return self.objective

    @property
    def exec_time(self) -> float:
        return self.solve_time_s


def json_number(v):
    """A float for JSON, or None for a missing or non-finite value (JSON has no inf/nan)."""
    return None if v is None or not np.isfinite(v) else float(v)


def json_value(obj):
    """``obj`` as plain JSON data, the one result-to-JSON path of the project.

    Dicts (keys as strings), lists (from tuples and numpy arrays), strings, bools, ints,
    and every float through ``json_number`` (non-finite -> None); numpy scalars as Python
    ones; an object with ``to_json()`` through it. Anything else is a TypeError. Numeric
    arrays and lists of plain scalars are converted in bulk (``_array_value``,
    ``_list_value``): a decision of 100,000 tasks in milliseconds.
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.ndarray):
        return _array_value(obj)
    if isinstance(obj, np.generic):
        return json_value(obj.item())
    if isinstance(obj, int):
        return obj
    if isinstance(obj, float):
        return json_number(obj)
    if isinstance(obj, dict):
        return {str(k): json_value(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return _list_value(obj)
    if hasattr(obj, "to_json"):
        return json_value(obj.to_json())
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def _array_value(arr: np.ndarray):
    """A numpy array as nested lists: bools and integers as they are, floats with the
    non-finite entries as None; other dtypes element by element."""
    if arr.dtype.kind in "biu":
        return arr.tolist()
    if arr.dtype.kind == "f":
        finite = np.isfinite(arr)
        if finite.all():
            return arr.tolist()
        out = arr.astype(object)
        out[~finite] = None
        return out.tolist()
    return json_value(arr.tolist())


#: Types a list may hold to be copied as it is (``_list_value``); floats need a finiteness check.
_PLAIN_TYPES = frozenset({type(None), bool, int, str})


def _list_value(items):
    """A list or tuple as a list: copied at once when it holds only plain scalars (finite
    floats included), else element by element through ``json_value``."""
    kinds = set(map(type, items))
    if kinds <= _PLAIN_TYPES or (kinds <= _PLAIN_TYPES | {float} and _finite_floats(items, kinds)):
        return list(items)
    return [json_value(v) for v in items]


def _finite_floats(items, kinds: set) -> bool:
    """Whether every float of ``items`` (a list of plain scalars, ``kinds`` its types) is finite."""
    floats = items if kinds == {float} else [v for v in items if type(v) is float]
    return bool(np.isfinite(np.array(floats, dtype=float)).all())


def make_rng(rng) -> tuple[np.random.Generator, int | None]:
    """``np.random.default_rng(rng)`` once, and the integer seed to report (None otherwise)."""
    seed = int(rng) if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) else None
    return np.random.default_rng(rng), seed


def replay_seed(rng) -> int:
    """The integer seed of a run that takes ``rng`` (None | int | Generator): the int itself,
    else one drawn from ``rng`` (fresh entropy for None). A method that derives everything
    from it and reports it can be replayed with ``--seed`` of the reported value."""
    gen, seed = make_rng(rng)
    return int(gen.integers(2**63 - 1)) if seed is None else seed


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
