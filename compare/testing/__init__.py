"""Test helpers for your own assignment method, for your own pytest suite (docs/plugins.md).

In the spirit of cvxpy's solver test helpers: seeded scenario factories (``small`` and
``paper`` presets, the three link models of docs/model.md section 3) and assertions that
judge a method by the model and the certified bound, never by what the method says::

    from compare.testing import make_scenario, assert_feasible, assert_within_bound

    def test_my_method_is_feasible():
        scen = make_scenario("paper", seed=3, link_model="blocked")
        assert_feasible(scen, my_method.solve(scen, rng=3))

    def test_my_method_is_near_the_bound():
        assert_within_bound(my_method, seeds=range(5), pct=10)

A method is a registered name (``formulations.registry``), a ``MethodSpec``, a module with
``solve`` or the ``solve`` callable itself (docs/interface.md "Python API"). A result is a
``SolveResult`` or the ``uavfog solve --json`` object. Every assertion raises
``AssertionError`` whose message names the method, the scenario's seed, preset and link
model, the violated constraints (docs/interface.md section 3 names) and the gap.

Only numpy and uavfog are imported here; the pytest fixtures live in
``compare.testing.fixtures`` (``from compare.testing.fixtures import *``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from formulations import registry
from formulations.core import scenario as scenario_io
from formulations.core import links
from formulations.core.model import (
    TOL,
    Decision,
    Scenario,
    constraint_label,
    decision_from_json,
    evaluate,
)
from formulations.core.result import SolveResult

__all__ = [
    "LINK_MODELS",
    "PRESETS",
    "GapReport",
    "GapRow",
    "assert_feasible",
    "assert_objective_reevaluated",
    "assert_same_seed_same_answer",
    "assert_within_bound",
    "certified_bound",
    "describe",
    "gap",
    "gaps",
    "make_scenario",
    "scenarios",
    "solve_with",
]

PRESETS = tuple(scenario_io.PRESETS)
#: The built-in link models (docs/model.md section 3), which the fixtures run through.
LINK_MODELS = links.BUILTIN
#: Result fields that measure wall time (differ between two identical runs).
TIMING_FIELDS = frozenset({"solve_time_s"})
#: Result fields computed from the decision (each UAV's budget use): compared after it, so a
#: difference is named where it starts.
DERIVED_FIELDS = frozenset({"channels_used", "cpu_used"})
#: Relative slack of ``objective >= lower bound`` (the bounds carry their own safety margins).
BOUND_TOL = 1e-7


# ---------------------------------------------------------------------------------------
# Scenarios
# ---------------------------------------------------------------------------------------


def make_scenario(preset: str = "small", seed: int = 0, *, link_model: str = "distance", **overrides) -> Scenario:
    """``generate(preset_params(preset, overrides), seed)``: the scenario ``uavfog scenario
    --preset PRESET --seed SEED --set link_model=... --set KEY=VALUE`` writes (same seed,
    same scenario). ``eps=X`` fixes the weight, as ``--set eps=X`` does (it is drawn otherwise)."""
    params = scenario_io.preset_params(preset, {"link_model": link_model, **overrides})
    return scenario_io.generate(params, int(seed), preset=preset, eps=params.eps if "eps" in overrides else None)


def scenarios(seeds, preset: str = "small", *, link_model: str = "distance", **overrides) -> list[Scenario]:
    """One scenario per seed (``make_scenario``)."""
    return [make_scenario(preset, s, link_model=link_model, **overrides) for s in seeds]


def describe(scenario: Scenario) -> str:
    """``seed 3 (preset paper, link model blocked, 36 tasks)``: where a failure happened."""
    return (f"seed {scenario.seed} (preset {scenario.preset}, link model {scenario.params.link_model}, "
            f"{scenario.n_tasks} tasks)")


# ---------------------------------------------------------------------------------------
# Methods and results
# ---------------------------------------------------------------------------------------


def _resolve(method) -> tuple[str, object, object]:
    """``(name, solve callable, spec or None)`` of a name, spec, module or callable."""
    if isinstance(method, str):
        method = registry.get("assignment", method)
    if isinstance(method, registry.MethodSpec):
        return method.name, method.entry, method
    if callable(getattr(method, "solve", None)):
        return getattr(method, "__name__", "method").rsplit(".", 1)[-1], method.solve, None
    if callable(method):
        return getattr(method, "__module__", "method").rsplit(".", 1)[-1], method, None
    raise TypeError(f"not a method: {method!r} (expected a registered name, a MethodSpec, a module with solve, or solve)")


def solve_with(method, scenario: Scenario, *, seed=0, at=None, settings=None) -> SolveResult:
    """``method``'s answer on ``scenario`` with ``rng=seed``. For a registered method,
    ``settings`` may be plain values (``{"n_particles": 8}``) built by its spec."""
    _, solve, spec = _resolve(method)
    if spec is not None and (settings is None or isinstance(settings, dict)):
        settings = spec.make_settings(settings)
    return solve(scenario, at=at, settings=settings, rng=seed)


def _parts(result) -> tuple[str, str, float | None, object, object]:
    """``(method, status, objective, decision or JSON decision, at)`` of a result or its JSON;
    AssertionError for anything else (None, a string, ...)."""
    if isinstance(result, SolveResult):
        return result.method, result.status, result.objective, result.decision, result.at
    if isinstance(result, dict):
        return result.get("method", "?"), result.get("status", "?"), result.get("objective"), result.get("decision"), None
    raise AssertionError(f"not a result: {type(result).__name__} {result!r:.80} (expected a SolveResult or its JSON object)")


def _result_json(name: str, result) -> dict:
    """The JSON object of a result (AssertionError if it is not one)."""
    _parts(result)
    return result if isinstance(result, dict) else result.to_json()


def _number(name: str, where: str, value) -> float:
    """``value`` as a float; AssertionError naming the method if it is not a real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise AssertionError(f"{name} on {where}: objective {value!r:.80} is not a number")
    return float(value)


def _decision(scenario: Scenario, decision):
    return decision_from_json(decision, scenario, source="result") if isinstance(decision, dict) else decision


def _evaluated(scenario: Scenario, name: str, decision, at):
    """The model's evaluation of a result's decision at ``at``; a decision the model cannot
    read (wrong type, shapes or values) is an AssertionError naming the method, never the
    model's own IndexError/ValueError/TypeError."""
    where = f"{name} on {describe(scenario)}"
    try:
        decision = _decision(scenario, decision)
        _check_shapes(scenario, decision, where)
        return evaluate(scenario, decision, at=at)
    except (ValueError, IndexError, TypeError, AttributeError, KeyError) as exc:
        raise AssertionError(f"{where}: the model cannot read the returned decision ({type(exc).__name__}: {exc})") from None


def _check_shapes(scenario: Scenario, decision, where: str) -> None:
    """One decision for this batch: per-task arrays (n,) (the UAVs too), per-MD arrays (K,),
    sites (n,) or (n, 3)."""
    if not isinstance(decision, Decision):
        raise AssertionError(f"{where}: decision is a {type(decision).__name__}, not a Decision")
    n, K = scenario.n_tasks, scenario.K
    expected = {"site": ((n,), (n, 3)), "channels": ((n,),), "p_uav": ((n,),), "f_uav": ((n,),), "uav": ((n,),),
                "p_md": ((K,),), "f_md": ((K,),)}
    for key, shapes in expected.items():
        shape = np.shape(getattr(decision, key))
        if shape not in shapes:
            raise AssertionError(f"{where}: decision.{key} has shape {shape}, expected "
                                 + " or ".join(map(str, shapes)) + f" ({n} tasks, {K} MDs)")


def _position(scenario: Scenario, at, result_at):
    if at is not None:
        return np.asarray(at, dtype=float)
    return np.asarray(scenario.uav_start if result_at is None else result_at, dtype=float)


def _violation_details(ev) -> list[str]:
    """``channel_budget (relative excess 0.125)``, one entry per violated constraint."""
    out = []
    for name, amount in ev.amounts.items():
        a = np.asarray(amount).reshape(-1)
        for k in np.flatnonzero(a > TOL):
            out.append(f"{constraint_label(name, k, len(a))} (relative excess {a[k]:.3g})")
    return out


# ---------------------------------------------------------------------------------------
# Assertions on one result
# ---------------------------------------------------------------------------------------


def assert_feasible(scenario: Scenario, result, *, at=None) -> None:
    """The returned decision is feasible under the model (``formulations.core.model.evaluate``)
    at ``at`` (default: the result's position, else the UAV start), with a finite objective."""
    name, status, _, decision, result_at = _parts(result)
    where = describe(scenario)
    if decision is None:
        raise AssertionError(f"{name} on {where}: no decision returned (status {status!r})")
    ev = _evaluated(scenario, name, decision, _position(scenario, at, result_at))
    problems = _violation_details(ev)
    if not math.isfinite(float(ev.objective)):
        problems.append("objective is not finite (a zero frequency or rate at a chosen site?)")
    if problems:
        raise AssertionError(f"{name} on {where}: decision (status {status!r}) is infeasible under the model: "
                             + ", ".join(problems))


def assert_objective_reevaluated(scenario: Scenario, result, *, at=None, rel_tol: float = 1e-9) -> None:
    """The reported objective is the model's ``S(q)`` of the returned decision (relative ``rel_tol``)."""
    name, status, objective, decision, result_at = _parts(result)
    where = describe(scenario)
    if decision is None or objective is None:
        raise AssertionError(f"{name} on {where}: no decision or no objective to re-evaluate (status {status!r})")
    objective = _number(name, where, objective)
    model = float(_evaluated(scenario, name, decision, _position(scenario, at, result_at)).objective)
    if not math.isclose(objective, model, rel_tol=rel_tol, abs_tol=0.0):
        diff = abs(objective - model) / abs(model) if model else math.inf
        raise AssertionError(f"{name} on {where}: reports objective {objective:.10g} but the model gives "
                             f"{model:.10g} for its decision (relative difference {diff:.3g} > {rel_tol:g})")


# ---------------------------------------------------------------------------------------
# Certified bound and gaps
# ---------------------------------------------------------------------------------------


def certified_bound(scenario: Scenario, *, at=None, bound: str = "best") -> float:
    """A proven lower bound on ``S*(q)``: the ``lower_bound`` of the registered method ``bound``
    (``best``: relaxation and exact MILP, the tightest; ``relax``: the convex relaxation, faster).
    Cached per scenario content, position and bound."""
    spec = registry.get("assignment", bound)
    if "lower_bound" not in spec.capabilities:
        raise ValueError(f"bound: method {bound!r} gives no certified lower bound")
    q = None if at is None else tuple(np.asarray(at, dtype=float).reshape(-1).tolist())
    key = (scenario_io.content_hash(scenario), q, bound)
    if key not in _BOUNDS:
        result = spec.entry(scenario, at=q, settings=None, rng=0)
        if result.lower_bound is None or not math.isfinite(result.lower_bound):
            raise RuntimeError(f"{bound} returned no finite lower bound on {describe(scenario)} (status {result.status})")
        _BOUNDS[key] = float(result.lower_bound)
    return _BOUNDS[key]


#: certified_bound's cache: (scenario file hash, position, bound) -> lower bound.
_BOUNDS: dict = {}


@dataclass(frozen=True)
class GapRow:
    """One seed: the method's re-evaluated objective, the certified bound and ``(S - LB) / LB``."""

    seed: int
    objective: float
    lower_bound: float
    gap: float

    def __str__(self) -> str:
        return f"seed {self.seed}: S = {self.objective:.6g}, LB = {self.lower_bound:.6g}, gap {100 * self.gap:.2f} %"


@dataclass(frozen=True)
class GapReport:
    """The gaps of one method on a set of seeds."""

    method: str
    preset: str
    link_model: str
    bound: str
    rows: list = field(default_factory=list)

    @property
    def worst(self) -> GapRow | None:
        return max(self.rows, key=lambda r: r.gap, default=None)

    @property
    def mean_gap(self) -> float:
        return float(np.mean([r.gap for r in self.rows])) if self.rows else math.nan

    def table(self) -> str:
        """A plain-text table: one line per seed, then the mean and the worst."""
        lines = [f"{self.method} vs the certified bound ({self.bound}), preset {self.preset}, link model {self.link_model}",
                 f"{'seed':>6} {'S':>14} {'LB':>14} {'gap %':>8}"]
        lines += [f"{r.seed:>6} {r.objective:>14.6g} {r.lower_bound:>14.6g} {100 * r.gap:>8.3f}" for r in self.rows]
        if self.rows:
            lines.append(f"mean gap {100 * self.mean_gap:.3f} %, worst {100 * self.worst.gap:.3f} % (seed {self.worst.seed})")
        return "\n".join(lines)


def gap(objective: float, lower_bound: float) -> float:
    """``(S - LB) / LB`` (0 when both are 0: an empty batch)."""
    if objective == lower_bound:
        return 0.0
    return (objective - lower_bound) / lower_bound if lower_bound > 0 else math.inf


def gaps(method, seeds, *, preset: str = "small", link_model: str = "distance", settings=None, bound: str = "best",
         at=None, **overrides) -> GapReport:
    """Solve ``make_scenario(preset, seed)`` with ``rng=seed`` for every seed; check each answer
    (``assert_feasible``, ``assert_objective_reevaluated``) and measure its gap to the bound."""
    name, _, _ = _resolve(method)
    report = GapReport(method=name, preset=preset, link_model=link_model, bound=bound)
    for seed in seeds:
        scen = make_scenario(preset, seed, link_model=link_model, **overrides)
        result = solve_with(method, scen, seed=seed, at=at, settings=settings)
        assert_feasible(scen, result, at=at)
        assert_objective_reevaluated(scen, result, at=at)
        _, _, _, decision, result_at = _parts(result)
        S = float(_evaluated(scen, name, decision, _position(scen, at, result_at)).objective)
        lb = certified_bound(scen, at=at, bound=bound)
        report.rows.append(GapRow(seed=int(seed), objective=S, lower_bound=lb, gap=gap(S, lb)))
    return report


def assert_within_bound(method, seeds, pct: float, *, preset: str = "small", link_model: str = "distance",
                        settings=None, bound: str = "best", at=None, **overrides) -> GapReport:
    """On every seed the method's decision is feasible, its objective re-evaluates exactly, and
    ``S <= (1 + pct/100) LB`` with LB the certified bound (``certified_bound``). Also fails when
    ``S < LB`` beyond rounding: then the decision or the bound is wrong. Returns the report."""
    report = gaps(method, seeds, preset=preset, link_model=link_model, settings=settings, bound=bound, at=at, **overrides)
    below = [r for r in report.rows if r.gap < -BOUND_TOL]
    above = [r for r in report.rows if r.gap > pct / 100.0 + BOUND_TOL]
    where = f"preset {preset}, link model {link_model}"
    if below:
        raise AssertionError(f"{report.method} ({where}): objective below the certified lower bound ({bound}), "
                             "so the decision or the bound is wrong: " + "; ".join(map(str, below)))
    if above:
        raise AssertionError(f"{report.method} ({where}): {len(above)} of {len(report.rows)} seeds more than "
                             f"{pct:g} % above the certified lower bound ({bound}): " + "; ".join(map(str, above)))
    return report


# ---------------------------------------------------------------------------------------
# Reproducibility
# ---------------------------------------------------------------------------------------


def _first_difference(a, b, path: str = "") -> str | None:
    """The first path where two JSON-like objects differ, with both values (keys in sorted
    order, a result's ``DERIVED_FIELDS`` last)."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=lambda k: (not path and k in DERIVED_FIELDS, str(k))):
            if k in TIMING_FIELDS and not path:
                continue
            d = _first_difference(a.get(k), b.get(k), f"{path}.{k}" if path else str(k))
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path}: {len(a)} vs {len(b)} entries"
        for i, (x, y) in enumerate(zip(a, b)):
            d = _first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if _same_value(a, b) else f"{path}: {a!r} vs {b!r}"


def _same_value(a, b) -> bool:
    """Equal, or both NaN (a deterministic method may answer NaN twice)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def assert_same_seed_same_answer(method, scenario: Scenario, *, seed: int = 0, at=None, settings=None) -> None:
    """Two calls with ``rng=seed`` give the same result JSON except timing (docs/interface.md
    section 8); the message names the first differing field."""
    name, _, _ = _resolve(method)
    first = _result_json(name, solve_with(method, scenario, seed=seed, at=at, settings=settings))
    second = _result_json(name, solve_with(method, scenario, seed=seed, at=at, settings=settings))
    diff = _first_difference(first, second)
    if diff:
        raise AssertionError(f"{name} on {describe(scenario)}: rng={seed} twice gave different answers: {diff}")

