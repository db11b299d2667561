"""``nlp``: every continuous variable of the exact model for FIXED sites, by CasADi + IPOPT.

For a site vector x (integer, docs/model.md section 5; for a fleet with each task's UAV
fixed too, section 12) the problem left is

    min  sum_ij D_ij + eps E_ij   at the fixed sites (the rows of ``formulations.core.costs``,
                                  built as CasADi expressions by ``task_costs``)
    s.t. the bounds of docs/model.md section 4, sum C <= N_c, sum f^U <= F_U (per UAV),

with ``p_j``, ``f_j`` shared by the tasks of MD j (the exact model, not the relaxation). It is
not convex in general (the shared power), so IPOPT runs from several starting points; each
run's own success flag is checked, and every candidate is re-evaluated by
``formulations.core.model.evaluate`` (the only judge of cost and feasibility). ``polish`` is the
function other methods call.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from formulations.assignment import fits, percell
from formulations.core import costs
from formulations.core.costs import shannon_rate
from formulations.core.errors import InputError
from formulations.core.model import DC, MD, UAV, Decision, Links, Scenario, evaluate, fleet_sites, links, task_gain
from formulations.core.result import IterationRecord, SolveResult, Stopwatch, certified, make_rng
from formulations.core.deadline import NEVER, Deadline
from formulations.core.feasibility import normalize, repair
from formulations.core.log import get_logger, solver_output
from formulations.core.ranges import Range, is_int
from formulations.core.scenario import MAX_UAV
from formulations.core.settings import Rule, Settings, setting
from formulations.core.termination import BUDGETED, Termination

log = get_logger(__name__)

_IPOPT = {
    "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-11,
    "ipopt.bound_relax_factor": 0.0, "ipopt.constr_viol_tol": 1e-10,
    "ipopt.acceptable_tol": 1e-9, "ipopt.mu_strategy": "adaptive",
}
#: IPOPT's iteration budget per start (``NlpSettings.termination.max_iterations``, IPOPT's ``max_iter``).
MAX_ITERATIONS = 500
#: IPOPT's return status when that budget ended a start.
BUDGET_ENDED = "Maximum_Iterations_Exceeded"
#: The message of a solve whose every start ended on the budget: its answer is still the
#: best candidate the model certified (the starting points are candidates too).
BUDGET_MESSAGE = ("IPOPT's iteration budget (termination.max_iterations) ended every start before convergence: "
                  "the best certified candidate")
# Variable scales: channels as is, powers in 0.1 W, frequencies in GHz.
_P, _F = 0.1, 1e9


@dataclass(frozen=True, kw_only=True)
class NlpSettings(Settings):
    """``site``: the fixed sites, MD 0, UAV 1, DC 2 per task (a fleet's: one of the ``2U + 1``
    sites of ``formulations.core.model.fleet_sites`` per task, which fixes its UAV too; None:
    each task's cheapest site under the relaxation's per-task costs, repaired into the
    budgets). ``extra_starts``: random starting points added to the deterministic ones
    (each one IPOPT run). ``termination.max_iterations``:
    IPOPT's iteration budget per start (its ``max_iter``); ``termination.time_limit``:
    seconds for the whole call (``polish_report``: IPOPT stops at the deadline, starts left
    then are skipped; status ``time_limit``)."""

    site: tuple | None = setting(None, none="the cheapest site of each task", rules=(
        Rule(f"a tuple of sites 0 (MD) | 1 + 2u (UAV u) | 2 + 2u (DC via UAV u), u < {MAX_UAV}",
             lambda s: s.site is None or all(is_int(v) and 0 <= v <= 2 * MAX_UAV for v in s.site)),))
    extra_starts: int = setting(1, Range(lo=0, hi=100, integer=True))
    termination: Termination = setting(Termination(max_iterations=MAX_ITERATIONS), uses=BUDGETED,
                                       needs=("max_iterations",))


@dataclass(frozen=True, kw_only=True, eq=False)
class Polished:
    """The best re-evaluated candidate and what IPOPT said about every start."""

    decision: Decision
    objective: float
    feasible: bool
    ipopt_success: tuple[bool, ...]
    ipopt_status: tuple[str, ...]
    objectives: tuple[float, ...]
    timed_out: bool = False


class _Layout:
    """Index bookkeeping of the NLP vector z = [C_O, pU_O, p_J, f_L, fU_U] (scaled), and
    each UAV's offloaded tasks (positions in O) and UAV tasks (positions in U)."""

    def __init__(self, scenario: Scenario, site: np.ndarray, uav: np.ndarray | None = None):
        j = scenario.task_md
        uav = np.zeros(len(site), np.int64) if uav is None else uav
        self.uav = uav
        self.O = np.flatnonzero(site != MD)
        self.U = np.flatnonzero(site == UAV)
        self.L = np.flatnonzero(site == MD)
        self.D = np.flatnonzero(site == DC)
        self.J_up = np.unique(j[self.O])
        self.J_loc = np.unique(j[self.L])
        sizes = [len(self.O), len(self.O), len(self.J_up), len(self.J_loc), len(self.U)]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])
        self.size = int(self.offsets[-1])
        self.O_of = [np.flatnonzero(uav[self.O] == u) for u in range(scenario.n_uav)]
        self.U_of = [np.flatnonzero(uav[self.U] == u) for u in range(scenario.n_uav)]

    def block(self, k):
        return slice(int(self.offsets[k]), int(self.offsets[k + 1]))


class _CasadiNamespace:
    """The array namespace of ``formulations.core.costs`` for CasADi expressions."""

    log1p = staticmethod(ca.log1p)


def task_costs(scenario: Scenario, site: np.ndarray, link: Links, lay: _Layout, z):
    """``D + eps E`` of every task (n,) at its fixed site as CasADi expressions of ``z``:
    the rows of the cost table ``formulations.core.costs`` (tests/test_costs.py checks them
    against the model)."""
    p = scenario.params
    C, pU, pJ, fL, fU = (z[lay.block(k)] for k in range(5))
    j, s, o, c = scenario.task_md, scenario.s, scenario.o, scenario.c
    out = [None] * scenario.n_tasks

    def put(rows, values):
        for k, row in enumerate(rows):
            out[row] = values[k]

    def pick(v, positions):
        return ca.vertcat(*[v[int(k)] for k in positions])

    if len(lay.L):
        f_md = pick(fL, np.searchsorted(lay.J_loc, j[lay.L])) * _F
        put(lay.L, costs.weighted(costs.md_cost(c[lay.L], f_md, p), p.eps))
    for rows in (lay.U, lay.D):
        if not len(rows):
            continue
        at = np.searchsorted(lay.O, rows)
        ch, p_uav = pick(C, at), pick(pU, at) * _P
        p_md = pick(pJ, np.searchsorted(lay.J_up, j[rows])) * _P
        g = task_gain(link, lay.uav[rows], j[rows])
        air = costs.radio(s[rows], o[rows], shannon_rate(ch, p_md, g, p, _CasadiNamespace),
                          shannon_rate(ch, p_uav, g, p, _CasadiNamespace), p_md, p_uav)
        if rows is lay.U:
            row = costs.uav_cost(c[rows], air, fU * _F, p)
        else:
            row = costs.dc_cost(s[rows], o[rows], c[rows], air, p)
        put(rows, costs.weighted(row, p.eps))
    return ca.vertcat(*out)


class _StopAt(ca.Callback):
    """IPOPT's iteration callback: asks it to stop (``User_Requested_Stop``) once
    ``deadline`` has passed, so every start ends by the one deadline of the call."""

    def __init__(self, deadline: Deadline, nx: int, ng: int):
        ca.Callback.__init__(self)
        self.deadline, self.nx, self.ng = deadline, nx, ng
        self.construct("stop_at_deadline", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        size = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng}.get(ca.nlpsol_out(i))
        return ca.Sparsity(0, 0) if size is None else ca.Sparsity.dense(size)

    def eval(self, arg):
        return [float(self.deadline.expired())]


#: IPOPT's status when ``_StopAt`` stopped it.
STOPPED = "User_Requested_Stop"


@dataclass(frozen=True, eq=False)
class _Problem:
    """The CasADi NLP of fixed sites: its IPOPT ``solver``, layout, variable bounds, budgets
    and objective function; ``stop``: the solver's ``_StopAt`` (held here: CasADi keeps no
    reference to a Python callback), None without a deadline."""

    solver: ca.Function
    lay: _Layout
    lbx: np.ndarray
    ubx: np.ndarray
    ubg: np.ndarray
    objective: ca.Function
    stop: _StopAt | None


def _build(scenario: Scenario, site: np.ndarray, link: Links, deadline: Deadline = NEVER,
           max_iterations: int = MAX_ITERATIONS, uav: np.ndarray | None = None) -> _Problem:
    """The CasADi NLP for fixed sites (and UAVs: each UAV's budgets, channels of UAV 0 .. U - 1
    then CPU); with a ``deadline``, IPOPT stops there (``_StopAt``)."""
    p = scenario.params
    lay = _Layout(scenario, site, uav)
    z = ca.SX.sym("z", lay.size)
    obj = ca.sum1(task_costs(scenario, site, link, lay, z))
    C, fU = z[lay.block(0)], z[lay.block(4)]
    constraints = ca.vertcat(*(_sum(C, lay.O_of[u]) for u in range(scenario.n_uav)),
                             *(_sum(fU, lay.U_of[u]) for u in range(scenario.n_uav)))
    scaled = [(p.C_min, p.C_max), (p.p_uav_min / _P, p.p_uav_max / _P), (p.p_md_min / _P, p.p_md_max / _P),
              (p.f_md_min / _F, p.f_md_max / _F), (p.f_uav_min / _F, p.f_uav_max / _F)]  # block by block
    sizes = np.diff(lay.offsets)
    lbx, ubx = (np.repeat([b[side] for b in scaled], sizes) for side in (0, 1))
    options = {**_IPOPT, "ipopt.max_iter": int(max_iterations)}
    stop = None if deadline.at is None else _StopAt(deadline, lay.size, constraints.numel())
    if stop is not None:
        options["iteration_callback"] = stop
    if solver_output(log):
        options = {**options, "ipopt.print_level": 5, "print_time": True}
    solver = ca.nlpsol("polish", "ipopt", {"x": z, "f": obj, "g": constraints}, options)
    return _Problem(solver=solver, lay=lay, lbx=lbx, ubx=ubx, ubg=np.repeat([p.N_c, p.F_U / _F], scenario.n_uav),
                    objective=ca.Function("S", [z], [obj]), stop=stop)


def _sum(v, members: np.ndarray):
    """``sum v[members]`` (0 without members; all of ``v``: ``ca.sum1(v)`` itself)."""
    if not len(members):
        return 0
    return ca.sum1(v) if len(members) == v.numel() else ca.sum1(v[[int(k) for k in members]])


def _to_z(lay: _Layout, d: Decision) -> np.ndarray:
    return np.concatenate([d.channels[lay.O], d.p_uav[lay.O] / _P, d.p_md[lay.J_up] / _P,
                           d.f_md[lay.J_loc] / _F, d.f_uav[lay.U] / _F])


def _from_z(scenario: Scenario, site: np.ndarray, lay: _Layout, z: np.ndarray) -> Decision:
    n, K = scenario.n_tasks, scenario.K
    out = {k: np.zeros(n) for k in ("channels", "p_uav", "f_uav")}
    out["uav"] = lay.uav
    out.update(p_md=np.zeros(K), f_md=np.zeros(K))
    out["channels"][lay.O] = z[lay.block(0)]
    out["p_uav"][lay.O] = z[lay.block(1)] * _P
    out["p_md"][lay.J_up] = z[lay.block(2)] * _P
    out["f_md"][lay.J_loc] = z[lay.block(3)] * _F
    out["f_uav"][lay.U] = z[lay.block(4)] * _F
    return Decision(site=site, **out)


def start_points(scenario: Scenario, site: np.ndarray, link: Links, rng: np.random.Generator, extra: int = 1,
                 uav: np.ndarray | None = None) -> list[Decision]:
    """Deterministic starts (maximal powers, each UAV's channels split among its tasks in
    proportion to sqrt(s + o) and equally, per-task optimal frequencies scaled into the
    budgets) plus ``extra`` random ones (``random_start``); ``uav``: each task's UAV (None:
    UAV 0)."""
    return [*fixed_starts(scenario, site, uav), *(random_start(scenario, site, rng, uav) for _ in range(extra))]


def fixed_starts(scenario: Scenario, site: np.ndarray, uav: np.ndarray | None = None) -> list[Decision]:
    """The deterministic starts of ``start_points``."""
    p = scenario.params
    n, K = scenario.n_tasks, scenario.K
    uav = np.zeros(n, np.int64) if uav is None else np.asarray(uav, dtype=np.int64)
    off = site != MD
    _, f_md = percell._compute_min(1.0, p.kappa_md, p.eps, p.f_md_min, p.f_md_max)
    _, f_uav = percell.uav_compute_min(scenario)
    base = dict(p_md=np.full(K, p.p_md_max), f_md=np.full(K, float(f_md)), p_uav=np.full(n, p.p_uav_max), f_uav=f_uav,
                uav=uav)
    weight = np.sqrt(scenario.s + scenario.o)
    starts = []
    for w in (weight, np.ones(n)):
        totals = np.array([np.sum(w[off & (uav == u)]) for u in range(scenario.n_uav)])
        share = p.N_c * w / np.maximum(totals[np.clip(uav, 0, scenario.n_uav - 1)], 1e-300)
        starts.append(Decision(site=site, channels=np.clip(share, p.C_min, p.C_max), **base))
    return [normalize(scenario, d) for d in starts]


def random_start(scenario: Scenario, site: np.ndarray, rng: np.random.Generator, uav: np.ndarray | None = None) -> Decision:
    """One random start: every continuous variable uniform within its bounds, normalized
    (``uav``: each task's UAV, None: UAV 0)."""
    p = scenario.params
    n, K = scenario.n_tasks, scenario.K
    return normalize(scenario, Decision(
        site=site, uav=uav, channels=rng.uniform(p.C_min, p.C_max, n), p_md=rng.uniform(p.p_md_min, p.p_md_max, K),
        f_md=rng.uniform(p.f_md_min, p.f_md_max, K), p_uav=rng.uniform(p.p_uav_min, p.p_uav_max, n),
        f_uav=rng.uniform(p.f_uav_min, p.f_uav_max, n)))


class _BuildClock:
    """What a CasADi build is expected to take: the seconds per task of the last build this
    process timed (``record``), or before the first one ``fits.estimate`` on a sample."""

    def __init__(self):
        self.per_task: float | None = None

    def expected(self, scenario: Scenario, site: np.ndarray, link: Links, uav: np.ndarray) -> float:
        if self.per_task is None:
            return fits.estimate(scenario, lambda sub: _build(sub, site[:sub.n_tasks], link, uav=uav[:sub.n_tasks]))
        return self.per_task * scenario.n_tasks

    def record(self, n_tasks: int, seconds: float) -> None:
        self.per_task = seconds / max(n_tasks, 1)


#: The builds of this process (``polish_report`` under a deadline).
BUILDS = _BuildClock()


def polish_report(scenario: Scenario, site, link: Links, start: Decision | None = None, *, rng=None, extra_starts: int = 1,
                  deadline: Deadline = NEVER, max_iterations: int = MAX_ITERATIONS, uav=None) -> Polished:
    """Optimize the continuous variables for fixed ``site`` (and a fleet's ``uav``; None:
    the ``start``'s, else UAV 0) from several starts (see module doc).

    Every IPOPT result is clipped into the bounds, scaled into the budgets (a change of the
    order of IPOPT's constraint tolerance) and re-evaluated by the model; the best feasible
    candidate wins. The starting points themselves are candidates too, so the result is
    never worse than the best start. The random starts are drawn one by one as they are
    tried. Past ``deadline`` nothing more starts and IPOPT stops (``_StopAt``): ``timed_out``,
    the best of the deterministic starts, the random ones tried and IPOPT's answers. The
    CasADi build cannot be cut: under a deadline it starts only when it is expected to end
    before it (``BUILDS``), else the starts are the candidates. ``max_iterations``: IPOPT's
    per start.
    """
    gen, _ = make_rng(rng)
    site = np.asarray(site, dtype=np.int64)
    if uav is None:
        uav = np.zeros(len(site), np.int64) if start is None else start.uav
    uav = np.asarray(uav, dtype=np.int64)
    given = [] if start is None else [normalize(scenario, Decision(site=site, uav=uav, channels=start.channels, p_md=start.p_md,
                                                                   f_md=start.f_md, p_uav=start.p_uav, f_uav=start.f_uav))]
    fixed = [*given, *fixed_starts(scenario, site, uav)]
    tried, results, success, status = [], [], [], []
    timed_out = scenario.n_tasks > 0 and not _build_fits(scenario, site, link, deadline, uav)
    building = Stopwatch()
    problem = _build(scenario, site, link, deadline, max_iterations, uav) if scenario.n_tasks and not timed_out else None
    if problem is not None:
        BUILDS.record(scenario.n_tasks, building.elapsed())
    if problem is not None and problem.lay.size:
        for d in itertools.chain(fixed, (random_start(scenario, site, gen, uav) for _ in range(extra_starts))):
            if deadline.expired():
                timed_out = True
                break
            tried.append(d)
            z0 = np.clip(_to_z(problem.lay, d), problem.lbx, problem.ubx)
            sol = problem.solver(x0=z0, lbx=problem.lbx, ubx=problem.ubx, lbg=-np.inf, ubg=problem.ubg)
            stats = problem.solver.stats()
            success.append(bool(stats["success"]))
            status.append(str(stats["return_status"]))
            timed_out |= status[-1] == STOPPED
            z = np.clip(np.asarray(sol["x"]).reshape(-1), problem.lbx, problem.ubx)
            results.append(normalize(scenario, _from_z(scenario, site, problem.lay, z)))
    candidates = [*fixed, *tried[len(fixed):], *results]  # the starts, then IPOPT's answers
    pop = Decision.stack(candidates)
    ev = evaluate(scenario, pop, link=link)
    obj = np.where(ev.feasible, ev.objective, np.inf)
    best = int(np.argmin(obj))
    return Polished(decision=candidates[best], objective=float(ev.objective[best]), feasible=bool(ev.feasible[best]),
                    ipopt_success=tuple(success), ipopt_status=tuple(status),
                    objectives=tuple(float(v) for v in ev.objective[len(candidates) - len(results):]), timed_out=timed_out)


def _build_fits(scenario: Scenario, site: np.ndarray, link: Links, deadline: Deadline, uav: np.ndarray) -> bool:
    """Whether the CasADi build is expected to end before ``deadline`` (``BUILDS``)."""
    if deadline.at is None:
        return True
    return not deadline.expired() and BUILDS.expected(scenario, site, link, uav) < deadline.remaining()


def polish(scenario: Scenario, site, link: Links, start: Decision | None = None, uav=None) -> Decision:
    """The best continuous variables for fixed ``site`` (``polish_report(...).decision``)."""
    return polish_report(scenario, site, link, start, rng=0, uav=uav).decision


def default_sites(scenario: Scenario, link: Links) -> tuple[np.ndarray, np.ndarray]:
    """Each task's cheapest site and UAV under its per-pair optimal costs (budgets ignored),
    then repaired into each UAV's caps (``formulations.core.feasibility.repair``, fixed seed)."""
    pt = percell.per_task(scenario, link, n_levels=50)
    options = percell.site_options(pt, pt.offload_ub[:, -1], percell.pair_compute_min(scenario, pt, 0.0))
    site, uav = fleet_sites(np.argmin(options, axis=-1))
    gen, _ = make_rng(0)
    d = Decision.stack(start_points(scenario, site, link, gen, 0, uav)[:1])  # no random starts: gen untouched
    repaired = repair(scenario, link, d, gen)
    return repaired.site[0], repaired.uav[0]


def fixed_sites(scenario: Scenario, link: Links, settings: NlpSettings) -> tuple[np.ndarray, np.ndarray]:
    """The sites and UAVs the NLP polishes: the settings' ``2U + 1`` sites (``fleet_sites``),
    else ``default_sites``."""
    if settings.site is None:
        return default_sites(scenario, link)
    return fleet_sites(np.asarray(settings.site, dtype=np.int64))


def _setup(scenario: Scenario, link: Links, settings: NlpSettings) -> None:
    """The set-up before IPOPT's first iteration (what ``fits`` times on a sample)."""
    site, uav = fixed_sites(scenario, link, settings)
    _build(scenario, site[:scenario.n_tasks], link, NEVER, settings.termination.max_iterations, uav[:scenario.n_tasks])


def solve(scenario: Scenario, *, at=None, settings: NlpSettings | None = None, rng=None, callback=None) -> SolveResult:
    """IPOPT for fixed sites at ``at``; status ``feasible`` (a local optimum, no bound, or the
    best certified candidate when the iteration budget ended every start, ``BUDGET_MESSAGE``),
    or ``time_limit`` when ``settings.termination.time_limit`` cut it (the best re-evaluated
    candidate so far); ``error`` when no start converged otherwise."""
    clock = Stopwatch()
    settings = settings or NlpSettings()
    time_limit = settings.termination.time_limit
    if settings.site is not None and len(settings.site) != scenario.n_tasks:
        raise InputError(f"site: one site per task ({scenario.n_tasks}), got {len(settings.site)}")
    if settings.site is not None and max(settings.site, default=0) > 2 * scenario.n_uav:
        raise InputError(f"site: {max(settings.site)} is not one of the fleet's 2U + 1 = {2 * scenario.n_uav + 1} sites "
                         f"(n_uav = {scenario.n_uav})")
    gen, seed = make_rng(rng)
    link = links(scenario, at)
    fits.refuse_unless_fits("nlp", scenario, time_limit, clock.elapsed(), lambda sub: _setup(sub, link, settings),
                            "the default sites' per-task staircases and the CasADi problem")
    site, uav = fixed_sites(scenario, link, settings)
    deadline = Deadline(None if time_limit is None else time_limit - clock.elapsed())
    rep = polish_report(scenario, site, link, rng=gen, extra_starts=settings.extra_starts, deadline=deadline,
                        max_iterations=settings.termination.max_iterations, uav=uav)
    objective, feasible = certified(scenario, rep.decision, link)
    if callback is not None:
        callback(IterationRecord(iteration=1, best_objective=objective, n_evaluations=len(rep.objectives), elapsed_s=clock.elapsed()))
    ok = feasible and any(rep.ipopt_success) if rep.ipopt_success else feasible
    budget_cut = feasible and not ok and BUDGET_ENDED in rep.ipopt_status
    return SolveResult(
        method="nlp", status=("time_limit" if rep.timed_out else "feasible") if feasible and (ok or rep.timed_out or budget_cut)
        else "error", message=BUDGET_MESSAGE if budget_cut and not rep.timed_out else "",
        objective=objective, decision=rep.decision,
        iterations=1, history=(objective,), solve_time_s=clock.elapsed(), seed=seed,
        n_evaluations=len(rep.objectives), at=link.at,
        info={"ipopt_success": rep.ipopt_success, "ipopt_status": rep.ipopt_status},
    )
