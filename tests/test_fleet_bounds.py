"""Certified bounds for a fleet (docs/formulations.md section 9) against an independent brute
force, and the fleet properties: more UAVs never cost more, no bound above any answer.

The brute force shares no code with the methods under test: every combination of sites and
UAVs the links allow, each with its continuous optimum from SciPy (SLSQP from several
starts) on docs/model.md section 4's cost written out again below (``_costs``), pruned by a
per-task lower bound (budgets and the per-MD sharing relaxed: one-dimensional SciPy minima
of the same formulas). The value of the best combination is the model's ``evaluate`` of its
decision, so the formulas are checked against the model too.
"""

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize, minimize_scalar

from compare.testing import make_scenario
from formulations import registry
from formulations.core.model import DC, MD, UAV, Decision, evaluate, fleet_site_index, links

#: Relative agreement of ``best`` with the brute force (the issue's done-when).
REL = 1e-6


def _rate(C, power, gain, p):
    """``C B log2(1 + power gain / (C B N0))`` (docs/model.md section 3)."""
    return C * p.B * np.log2(1.0 + power * gain / (C * p.B * p.N0))


def _costs(scen, gain, site, C, p_md, f_md, p_uav, f_uav):
    """``D + eps E`` per task (docs/model.md section 4) at per-task variables (``p_md``,
    ``f_md`` already those of each task's MD) and gains (each task's MD from its UAV)."""
    p, s, o, c = scen.params, scen.s, scen.o, scen.c
    with np.errstate(divide="ignore", invalid="ignore"):
        local = c / f_md + p.eps * p.kappa_md * c * f_md**2
        up, down = s / _rate(C, p_md, gain, p), o / _rate(C, p_uav, gain, p)
        radio = up + down + p.eps * (p_md * up + p_uav * down)
        on_uav = radio + c / f_uav + p.eps * p.kappa_uav * c * f_uav**2
        via = radio + (s + o) / p.R_b + c / p.f_dc + p.eps * p.P_b * s / p.R_b
    return np.where(site == MD, local, np.where(site == UAV, on_uav, via))


class Combination:
    """One combination of sites and UAVs: its used variables scaled to the unit cube, the
    objective with its difference-quotient gradient (one vectorized evaluation of the
    points), and the per-UAV budgets as SLSQP constraints."""

    NAMES = ("channels", "p_uav", "f_uav", "p_md", "f_md")

    def __init__(self, scen, link, site, uav):
        p = scen.params
        self.scen, self.site, self.uav = scen, np.asarray(site), np.asarray(uav)
        self.gain = link.uav_gain()[self.uav, scen.task_md]
        off, on = self.site != MD, self.site == UAV
        used = {"channels": np.flatnonzero(off), "p_uav": np.flatnonzero(off), "f_uav": np.flatnonzero(on),
                "p_md": np.unique(scen.task_md[off]), "f_md": np.unique(scen.task_md[~off])}
        bounds = {"channels": (p.C_min, p.C_max), "p_uav": (p.p_uav_min, p.p_uav_max), "f_uav": (p.f_uav_min, p.f_uav_max),
                  "p_md": (p.p_md_min, p.p_md_max), "f_md": (p.f_md_min, p.f_md_max)}
        self.layout = [(name, int(k)) for name in self.NAMES for k in used[name]]
        self.lo = np.array([bounds[name][0] for name, _ in self.layout])
        self.hi = np.array([bounds[name][1] for name, _ in self.layout])
        self.columns = {name: (np.array([c for c, (nm, _) in enumerate(self.layout) if nm == name], dtype=int),
                               used[name]) for name in self.NAMES}
        self.top = {name: bounds[name][1] for name in self.NAMES}

    def values(self, Y):
        """The five variable arrays at points ``Y`` (B, m) of the cube, unused entries at their upper bounds."""
        X = self.lo + np.clip(Y, 0.0, 1.0) * (self.hi - self.lo)
        sizes = {"channels": self.scen.n_tasks, "p_uav": self.scen.n_tasks, "f_uav": self.scen.n_tasks,
                 "p_md": self.scen.K, "f_md": self.scen.K}
        out = {}
        for name in self.NAMES:
            v = np.full((len(Y), sizes[name]), self.top[name])
            cols, where = self.columns[name]
            v[:, where] = X[:, cols]
            out[name] = v
        return out

    def objectives(self, Y):
        v, j = self.values(Y), self.scen.task_md
        return np.sum(_costs(self.scen, self.gain, self.site, v["channels"], v["p_md"][:, j], v["f_md"][:, j],
                             v["p_uav"], v["f_uav"]), axis=-1)

    def objective_and_gradient(self, y, h=1e-8):
        """The objective and its one-sided difference quotients, stepping into the cube."""
        step = np.where(y + h <= 1.0, h, -h)
        f = self.objectives(np.vstack([y, y + np.diag(step)]))
        return f[0], (f[1:] - f[0]) / step

    def constraints(self):
        p, out = self.scen.params, []
        for u in range(self.scen.n_uav):
            for name, budget in (("channels", p.N_c), ("f_uav", p.F_U)):
                m = [c for c, (nm, k) in enumerate(self.layout) if nm == name and self.uav[k] == u]
                if m:
                    out.append({"type": "ineq", "fun": lambda y, m=m, b=budget: (b - np.sum(self.lo[m] + y[m] * (
                        self.hi[m] - self.lo[m]))) / b})
        return out

    def decision(self, y):
        v = {name: a[0] for name, a in self.values(y[None, :]).items()}
        for name, used in (("channels", self.site != MD), ("p_uav", self.site != MD), ("f_uav", self.site == UAV)):
            v[name] = np.where(used, v[name], 0.0)
        return Decision(site=self.site, uav=np.where(self.site == MD, 0, self.uav), **v)


def _continuous_optimum(scen, link, site, uav) -> float:
    """The combination's continuous optimum: SLSQP from the box's upper corner and middle,
    the model's objective of the best feasible point."""
    combo = Combination(scen, link, site, uav)
    m = len(combo.lo)
    if not m:
        return float(evaluate(scen, combo.decision(np.zeros(0)), link=link).objective)
    best = np.inf
    for y0 in (np.ones(m), np.full(m, 0.5)):
        res = minimize(combo.objective_and_gradient, y0, jac=True, method="SLSQP", bounds=[(0.0, 1.0)] * m,
                       constraints=combo.constraints(), options={"ftol": 1e-12, "maxiter": 200})
        ev = evaluate(scen, combo.decision(np.clip(res.x, 0, 1)), link=link)
        if ev.feasible:
            best = min(best, float(ev.objective))
    return best


def _least(f, lo, hi) -> float:
    return float(minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13 * hi}).fun)


def _piece_minimum(scen, link, i, s, u) -> float:
    """Task i's least cost at site s served by UAV u (budgets and sharing relaxed): channels
    at ``C_max`` (the cost falls in C), then one bounded SciPy minimum per remaining term."""
    p = scen.params
    c, si, oi = scen.c[i], scen.s[i], scen.o[i]
    if s == MD:
        return _least(lambda f: c / f + p.eps * p.kappa_md * c * f**2, p.f_md_min, p.f_md_max)
    g = link.uav_gain()[u, scen.task_md[i]]
    up = _least(lambda q: si * (1 + p.eps * q) / _rate(p.C_max, q, g, p), p.p_md_min, p.p_md_max)
    down = _least(lambda q: oi * (1 + p.eps * q) / _rate(p.C_max, q, g, p), p.p_uav_min, p.p_uav_max)
    if s == UAV:
        return up + down + _least(lambda f: c / f + p.eps * p.kappa_uav * c * f**2, p.f_uav_min, p.f_uav_max)
    return up + down + (si + oi) / p.R_b + c / p.f_dc + p.eps * p.P_b * si / p.R_b


def _within_caps(scen, site, uav) -> bool:
    """No UAV serves more tasks than its budgets can hold at the lower bounds."""
    p = scen.params
    return all(np.sum((site == UAV) & (uav == u)) * p.f_uav_min <= p.F_U
               and np.sum((site != MD) & (uav == u)) * p.C_min <= p.N_c for u in range(scen.n_uav))


def brute_force(scen):
    """The optimum over every combination of sites and UAVs the links allow (module doc):
    its value, the combinations solved and the combinations in all."""
    link = links(scen)
    choices = [[(MD, 0)] + [(s, u) for u in range(scen.n_uav) if link.uav_can()[u, scen.task_md[i]] for s in (UAV, DC)]
               for i in range(scen.n_tasks)]
    pieces = {(i, s, u): _piece_minimum(scen, link, i, s, u) for i, options in enumerate(choices) for s, u in options}
    combos = sorted((sum(pieces[(i,) + c] for i, c in enumerate(combo)), combo)
                    for combo in itertools.product(*choices))
    best, solved = np.inf, 0
    for bound, combo in combos:
        if bound * (1 - 1e-6) >= best:
            break
        site, uav = (np.array(v) for v in zip(*combo))
        if _within_caps(scen, site, uav):
            best = min(best, _continuous_optimum(scen, link, site, uav))
            solved += 1
    return best, solved, len(combos)


def _tiny_fleets(U, tasks, count):
    """``small`` fleets (3 MDs, every one in every UAV's range) with binding budgets: 2
    channels and 2.5 GHz of CPU per UAV, so the fleet's size matters."""
    out, seed = [], 0
    while len(out) < count:
        scen = make_scenario("small", seed, n_uav=U, N_c=2.0, F_U=2.5e9)
        if scen.n_tasks == tasks:
            out.append(scen)
        seed += 1
    return out


def _bounds(scen, best_settings=None):
    """relax, exact and best (with ``best_settings``, e.g. ``{"target_gap": 0.0}``) at the starts."""
    out = {}
    for name in ("relax", "exact", "best"):
        spec = registry.get("assignment", name)
        values = best_settings if name == "best" else None
        out[name] = spec.entry(scen, at=None, settings=spec.make_settings(values), rng=0)
    return out


def _assert_best_is_the_brute_force(scen):
    """The fleet's optimum is below the first UAV's alone (the budgets bind, so the UAV
    choice matters); ``best`` searching its whole move budget (``target_gap`` 0: the one power an MD shares
    between two UAVs is relaxed by every bound, so with its default target of 1e-3 ``best``
    may stop, certified, a few 1e-5 above the optimum) equals the brute force within ``REL``,
    and no method's lower bound is above it."""
    brute, solved, total = brute_force(scen)
    assert solved < total
    alone = make_scenario("small", scen.seed, N_c=2.0, F_U=2.5e9)
    assert brute < brute_force(alone)[0] * (1 - 1e-3), "a tiny fleet where the UAV choice matters"
    results = _bounds(scen, {"target_gap": 0.0})
    best = results["best"]
    assert abs(best.objective - brute) <= REL * brute, (best.objective, brute)
    for name, res in results.items():
        assert res.lower_bound <= brute * (1 + 1e-12), name
    spec = registry.get("assignment", "nlp")
    fixed = spec.make_settings({"site": fleet_site_index(best.decision.site, best.decision.uav).tolist()})
    polished = spec.entry(scen, at=None, settings=fixed, rng=0)
    assert abs(polished.objective - brute) <= REL * brute, "the NLP at the optimal sites and UAVs"


@pytest.mark.parametrize("scen", _tiny_fleets(2, 3, 1) + _tiny_fleets(3, 3, 1), ids=lambda s: f"U{s.n_uav}-seed{s.seed}")
def test_best_equals_the_brute_force_on_tiny_fleets_and_no_bound_exceeds_it(scen):
    _assert_best_is_the_brute_force(scen)


@pytest.mark.slow
@pytest.mark.parametrize("scen", _tiny_fleets(2, 4, 2) + _tiny_fleets(3, 4, 1),
                         ids=lambda s: f"U{s.n_uav}-n{s.n_tasks}-seed{s.seed}")
def test_best_equals_the_brute_force_on_more_tiny_fleets(scen):
    _assert_best_is_the_brute_force(scen)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), U=st.integers(2, 4))
def test_more_uavs_never_cost_more(seed, U):
    """``best`` with U UAVs at their starts is at most ``best`` with the first alone."""
    fleet = make_scenario("paper", seed, n_uav=U)
    alone = make_scenario("paper", seed)
    best = registry.get("assignment", "best")
    many, one = (best.entry(s, at=None, settings=None, rng=0) for s in (fleet, alone))
    assert many.objective <= one.objective * (1 + 1e-9)
    assert many.lower_bound <= one.objective * (1 + 1e-12)


TEN = {"termination": {"max_iterations": 10}}
HEURISTICS = {"ran": {}, "ga": TEN, "pso": TEN, "ca": TEN}


def _heuristic_answers(scen, seed):
    out = {}
    for name, values in HEURISTICS.items():
        spec = registry.get("assignment", name)
        out[name] = spec.entry(scen, at=None, settings=spec.make_settings(values), rng=seed).objective
    return out


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), U=st.integers(2, 8))
def test_a_fleets_relaxation_bound_is_below_every_heuristic(seed, U):
    scen = make_scenario("paper", seed, n_uav=U)
    bound = registry.get("assignment", "relax").entry(scen, at=None, settings=None, rng=0).lower_bound
    for name, objective in _heuristic_answers(scen, seed).items():
        assert bound <= objective, name


@pytest.mark.slow
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), U=st.integers(2, 8))
def test_every_fleet_bound_is_below_every_heuristic(seed, U):
    scen = make_scenario("paper", seed, n_uav=U)
    answers = _heuristic_answers(scen, seed)
    for name, res in _bounds(scen).items():
        for heuristic, objective in answers.items():
            assert res.lower_bound <= objective, (name, heuristic)
