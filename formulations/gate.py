"""The gate every method's answer passes before it is printed, stored, plotted or used in a
bound (docs/plugins.md section "What the gate checks").

A method's ``solve``/``plan`` is called only through ``registry.MethodSpec.entry``, which
calls it and hands the result to ``vet`` (assignment) or ``vet_path`` (planner). Nothing a
method reports is trusted: the decision is checked against the scenario's shapes and site
codes, re-evaluated by the model (``formulations.core.result.certified``: objective in
float64, feasibility with the named violations), its status must agree with that, a
lower bound is kept only from a method whose spec declares ``lower_bound`` and only when it
does not exceed the certified objective, and ``optimal`` stands only from a method that
declares ``exact`` with a certified gap within ``formulations.core.result.OPTIMALITY_TOLERANCE``
(else it is read as ``feasible``). A result that fails raises ``MethodError`` (exit 2)
naming the method and what failed; so does a method that raises or exits.

This module sits above ``formulations.core`` (it reads the planners' ``PathResult``), next
to the registry that calls it.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import replace

import numpy as np

from formulations.core.errors import InputError, MethodError, UavfogError
from formulations.core.grid import Grid
from formulations.core.model import SITES, Decision, Scenario, evaluate, links
from formulations.core.result import ANSWER_STATUSES, STATUSES, SolveResult, certified, optimality_shortfall
from formulations.paths.graph import PathResult, score

#: Relative tolerance of a reported objective, R or length against the model's value, and
#: of a lower bound above the certified objective (float64 sums in another order).
REL_TOL = 1e-6
#: How a note and the message begin when the gate reads an ``optimal`` as ``feasible``.
DEMOTED = "status 'optimal' read as 'feasible'"
#: Statuses a planner may report (docs/interface.md ``plan``).
PATH_STATUSES = ("optimal", "feasible", "bound", "time_limit", "iteration_limit")
#: Path statuses that come with a flyable path.
PATH_ANSWER_STATUSES = ("optimal", "feasible")


def call(spec, function, *args, **kwargs):
    """``function(*args, **kwargs)`` of method ``spec``: an exception that is not one of
    uavfog's own (``UavfogError``: bad input, infeasible) or a ``SystemExit`` becomes
    that method's ``MethodError``."""
    try:
        return function(*args, **kwargs)
    except UavfogError:
        raise
    except SystemExit as exc:
        raise MethodError(f"method {spec.name!r}: called exit({exc.code!r}) instead of returning a result") from None
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 -- any failure of a method is that method's error
        raise MethodError(f"method {spec.name!r}: raised {type(exc).__name__}: {exc}") from None


def refuse_unless_fleet(spec, scenario: Scenario) -> None:
    """A fleet (``n_uav > 1``) goes only to a method whose spec declares ``fleet``: one line
    (``InputError``, exit 2) naming the method and the fleet, before the method runs on
    shapes it was not written for."""
    if scenario.n_uav > 1 and "fleet" not in spec.capabilities:
        raise InputError(f"method {spec.name!r} serves one UAV (its spec does not declare the capability 'fleet'); "
                         f"the scenario has a fleet of n_uav = {scenario.n_uav} UAVs")


def vet(spec, scenario: Scenario, at, result) -> SolveResult:
    """``result`` of assignment method ``spec`` at UAV position ``at``, certified by the
    model, or ``MethodError`` naming the method and what failed (module doc).

    Returns the result with ``objective`` the model's value of its decision, ``at`` the
    position solved, the lower bound dropped when the spec does not declare ``lower_bound``
    (noted in ``info["gate"]``), and ``optimal`` read as ``feasible`` (noted, and said in
    ``message``) from a method without ``exact`` or when the certified gap of the kept
    lower bound exceeds ``OPTIMALITY_TOLERANCE``.
    """
    fail = _failer(spec)
    if not isinstance(result, SolveResult):
        fail(f"returned {type(result).__name__}, not a SolveResult")
    if result.status not in STATUSES:
        fail(f"unknown status {result.status!r}")
    if not isinstance(result.info, dict):
        fail(f"info must be a dict, got {type(result.info).__name__}")
    objective = _number_or_none(fail, "objective", result.objective)
    lower_bound = _number_or_none(fail, "lower_bound", result.lower_bound)
    for k, h in enumerate(result.history):
        _number_or_none(fail, f"history[{k}]", h)
    notes, status = [], result.status
    link = links(scenario, at)
    if result.decision is None:
        if status in ("optimal", "feasible") or (status == "time_limit" and objective is not None):
            fail(f"status {status!r} without a decision")
    else:
        _check_decision(fail, scenario, result.decision)
        model, feasible = certified(scenario, result.decision, link)
        if not feasible and status in ANSWER_STATUSES:
            ev = evaluate(scenario, result.decision, link=link)
            named = ", ".join(ev.violations()[:5]) or f"objective {model}"
            fail(f"status {status!r} for a decision the model rejects ({named})")
        if objective is not None and not _close(objective, model):
            fail(f"reported objective {objective:.9g}, the model's value of its decision is {model:.9g}")
        objective = model
    if lower_bound is not None:
        if "lower_bound" not in spec.capabilities:
            notes.append(f"lower_bound {lower_bound:.9g} dropped: the method does not declare the capability")
            lower_bound = None
        elif objective is not None and math.isfinite(objective) and lower_bound > objective + REL_TOL * max(1.0, abs(objective)):
            fail(f"lower_bound {lower_bound:.9g} exceeds the certified objective {objective:.9g}")
    demoted = _uncertified(spec, status, objective, lower_bound)
    if demoted:
        notes.append(demoted)
        status = "feasible"
    info = {**result.info, "gate": notes} if notes else result.info
    return replace(result, method=spec.name, status=status, message=demoted or result.message, objective=objective,
                   lower_bound=lower_bound, at=link.at, info=info)


def _uncertified(spec, status: str, objective, lower_bound) -> str:
    """Why a status ``optimal`` cannot stand (read as ``feasible``), or "": it needs the
    capability ``exact`` and a certified gap within ``OPTIMALITY_TOLERANCE``
    (``within_tolerance``), whatever the method's settings allowed."""
    if status != "optimal":
        return ""
    if "exact" not in spec.capabilities:
        return f"{DEMOTED}: the method does not declare the capability 'exact'"
    why = optimality_shortfall(objective, lower_bound)
    return f"{DEMOTED}: {why}" if why else ""


def vet_path(spec, grid: Grid, start, goal, result, *, phi: float = 2.0) -> PathResult:
    """``result`` of planner ``spec`` from cell ``start`` to ``goal``: a path must be an
    (n, 2) array of finite points that starts and ends in those cells and touches no
    blocked cell; R (turn exponent ``phi``), length and turns are re-scored by the model; a
    lower bound is kept under the same rules as ``vet``. ``MethodError`` naming the planner
    otherwise."""
    fail = _failer(spec)
    if not isinstance(result, PathResult):
        fail(f"returned {type(result).__name__}, not a PathResult")
    if result.status not in PATH_STATUSES:
        fail(f"unknown status {result.status!r} (expected one of {', '.join(PATH_STATUSES)})")
    reported = {k: _number_or_none(fail, k, getattr(result, k)) for k in ("R", "length", "lower_bound")}
    try:
        points = np.asarray(result.path, dtype=float).reshape(-1, 2)
    except (TypeError, ValueError):
        fail("path must be an (n, 2) array of numbers")
    if not np.all(np.isfinite(points)):
        fail("path holds non-finite points")
    R, length, turns = None, None, None
    if len(points) and result.status != "bound":
        _check_path(fail, grid, start, goal, points)
        value = score(grid, points, phi)
        R, length, turns = value.R, value.length, value.turns
        for name, model in (("R", R), ("length", length)):
            if reported[name] is not None and not _close(reported[name], model):
                fail(f"reported {name} {reported[name]:.9g}, the model's value of its path is {model:.9g}")
    elif result.status in PATH_ANSWER_STATUSES:
        fail(f"status {result.status!r} without a path")
    else:
        length = reported["length"]
    lower_bound = reported["lower_bound"]
    if lower_bound is not None:
        if "lower_bound" not in spec.capabilities:
            lower_bound = None
        elif R is not None and lower_bound > R + REL_TOL * max(1.0, R):
            fail(f"lower_bound {lower_bound:.9g} exceeds the path's R {R:.9g}")
    return replace(result, R=R, length=length, turns=turns, path=points, lower_bound=lower_bound)


def _failer(spec):
    def fail(reason: str):
        raise MethodError(f"method {spec.name!r}: {reason}")
    return fail


def _number_or_none(fail, name: str, value):
    """``value`` as a float (inf allowed, not nan), or None; fail on anything else."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        fail(f"{name} must be a number or None, got {type(value).__name__} {value!r:.40}")
    value = float(value)
    if math.isnan(value):
        fail(f"{name} is NaN")
    return value


def _close(reported: float, model: float) -> bool:
    if math.isinf(reported) or math.isinf(model):
        return reported == model
    return abs(reported - model) <= REL_TOL * max(1.0, abs(model))


def _check_decision(fail, scenario: Scenario, decision) -> None:
    """Shapes, dtypes, site codes and UAV indices of one decision against ``scenario`` (n
    tasks, K MDs, ``n_uav`` UAVs)."""
    if not isinstance(decision, Decision):
        fail(f"decision must be a Decision, got {type(decision).__name__}")
    n, K = scenario.n_tasks, scenario.K
    for name, length in (("channels", n), ("p_uav", n), ("f_uav", n), ("p_md", K), ("f_md", K)):
        arr = getattr(decision, name)
        if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "fiu" or arr.shape != (length,):
            fail(f"decision.{name} must be {length} numbers (one per {'task' if length == n else 'MD'}), "
                 f"got shape {np.shape(arr)}")
        if not np.all(np.isfinite(arr)):
            fail(f"decision.{name} holds non-finite values")
    site = decision.site
    if not isinstance(site, np.ndarray) or site.dtype.kind not in "fiu":
        fail("decision.site must be an array of site codes")
    if site.shape == (n,):
        if site.dtype.kind == "f" or not np.all(np.isin(site, np.arange(len(SITES)))):
            fail(f"decision.site must hold the codes {', '.join(f'{k} ({s})' for k, s in enumerate(SITES))}")
    elif site.shape == (n, len(SITES)):
        if not np.all(np.isfinite(site)):
            fail("decision.site fractions hold non-finite values")
    else:
        fail(f"decision.site must have shape ({n},) for {n} tasks (or ({n}, 3) fractions), got {site.shape}")
    uav, U = decision.uav, scenario.n_uav
    if not isinstance(uav, np.ndarray) or uav.dtype.kind not in "iu" or uav.shape != (n,):
        fail(f"decision.uav must be {n} UAV indices (one per task), got shape {np.shape(uav)}")
    if not np.all((uav >= 0) & (uav < U)):
        fail(f"decision.uav must hold UAV indices 0 to {U - 1} (n_uav = {U}), got {int(uav[(uav < 0) | (uav >= U)][0])}")


def _check_path(fail, grid: Grid, start, goal, points: np.ndarray) -> None:
    """The polyline starts in cell ``start``, ends in ``goal``, stays in the map and
    touches no blocked cell (edges and corners included, docs/model.md section 6)."""
    for name, cell, point in (("start", start, points[0]), ("end", goal, points[-1])):
        if tuple(grid.cell_of(point).tolist()) != tuple(int(v) for v in cell):
            fail(f"path {name} {point.tolist()} is not in cell {tuple(cell)}")
    if len(points) > 1 and np.any(grid.segments_hit(points[:-1], points[1:], closed=True)):
        fail("path touches a blocked cell")
