"""Every setting of every registered method accepts a declared range, checked where the
settings are made (``formulations.core.settings``, docs/interface.md section 10).

The methods are read from the registry (with the mission's stop settings and the stream's
hindsight and receding settings), so a new method is covered without editing this
file: each numeric or named field has a range, every value outside it is refused with an
``InputError`` naming the key (through ``import uavfog`` for all, through the command line
for a sample and for each reproduction of a reported failure), and values inside it compute on a
small scenario: the range ends, and values hypothesis draws.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import uavfog
from compare.testing import make_scenario
from formulations import registry
from formulations.assignment.relax import conic_solvers
from formulations.core import scenario as sc
from formulations.core.errors import InputError
from formulations.core.jobs import max_jobs
from formulations.core.result import STATUSES
from formulations.core.settings import MAX_ENTRIES, SettingError, accepted, default_of
from formulations.core.termination import BUDGETED, CONVERGING, Termination, check_time_limit
from formulations.gate import PATH_STATUSES
from formulations.mission.bounds import BOUNDS
from formulations.mission.global_stop import GlobalSettings
from formulations.mission.search import TdoSettings
from formulations.stream.hindsight import HindsightSettings
from formulations.stream.policies import RecedingSettings
from tests.support import load_script, run_cli

#: A batch of 3 MDs on a 20 x 20 grid: every in-range setting computes in about a second.
TINY = make_scenario("small", 1)
#: What the stop settings' missions assign with (their own settings are under test).
QUICK_CA = {"n_particles": 4, "termination": {"max_iterations": 3}}


def owners() -> list[tuple[str, str, str, type]]:
    """``(id, kind, name, settings class)``: every registered method with settings fields, the
    mission's two stop settings (``--stop-option``) and the stream's (``uavfog stream --option``)."""
    out = []
    for kind in registry.KINDS:
        for spec in registry.specs(kind):
            cls = spec.settings_class()
            if cls is not None and dataclasses.fields(cls):
                out.append((f"{kind}-{spec.name}", kind, spec.name, cls))
    return out + [("stop-search", "stop", "search", TdoSettings), ("stop-global", "stop", "global", GlobalSettings),
                  ("stream-hindsight", "stream", "hindsight", HindsightSettings),
                  ("stream-receding", "stream", "receding", RecedingSettings)]


OWNERS = owners()


def leaves(cls, prefix: str = "", offered=None, needs=()):
    """``(dotted key, field, required)`` of every key ``--option`` takes, as
    ``formulations.options.describe`` flattens them (``required``: a nested field the method
    cannot do without)."""
    for f in dataclasses.fields(cls):
        if offered is not None and f.name not in offered:
            continue
        default = default_of(f)
        if dataclasses.is_dataclass(default):
            yield from leaves(type(default), f"{prefix}{f.name}.", f.metadata.get("uses"), f.metadata.get("needs", ()))
        else:
            yield f"{prefix}{f.name}", f, f.name in needs


#: Values outside a field that only ``rules`` check (no ``Range``): one list per key.
RULE_VIOLATIONS = {
    "bounds": [(), ("cheap", "nearby"), "cheap"],
    "jobs": [0, max_jobs() + 1, 2.0, True],
    "site": [(0, 2 * sc.MAX_UAV + 1), (-1,), (0.5,), (True,)],
    "solver": ["NOSUCH", "GUROBI" if "GUROBI" not in conic_solvers() else "NOSUCH2"],
}


def outside(key: str, f, required: bool) -> list:
    """Values field ``f`` refuses: just below and above its range, non-integers and bools
    for an integer, non-finite numbers and text for a float, an unknown name, a number for
    a bool, None where None is not accepted, and ``RULE_VIOLATIONS``."""
    rng = f.metadata.get("range")
    out = list(RULE_VIOLATIONS.get(key.rsplit(".", 1)[-1], ()))
    if rng is not None and rng.choices:
        out.append("no-such-choice")
    elif rng is not None:
        out.append(rng.lo if rng.lo_open else rng.lo - 1 if rng.integer else math.nextafter(rng.lo, -math.inf))
        out.append(rng.hi + 1 if rng.integer else math.nextafter(rng.hi, math.inf))
        out += [2.5, True] if rng.integer else [math.inf, math.nan, "1"]
    elif isinstance(default_of(f), bool):
        out.append(1)
    if required or not f.metadata.get("none"):
        out.append(None)
    return out


CASES = [(owner, key, f, required) for owner in OWNERS for key, f, required in leaves(owner[3])]


def through_api(kind: str, name: str, options: dict, *, time_limit=None):
    """The method (or the mission's stop) through ``import uavfog`` on ``TINY``."""
    if kind == "assignment":
        return uavfog.solve(TINY, name, options=options, seed=0, time_limit=time_limit)
    if kind == "planner":
        return uavfog.plan(TINY, name, options=options, seed=0, time_limit=time_limit)
    if kind == "stream":
        return uavfog.stream(TINY, 2, name, assign="ran", options=options, seed=0, time_limit=time_limit)
    if name == "search":
        return uavfog.mission(TINY, "tdo", assign_options=QUICK_CA, stop_options=options, seed=0, time_limit=time_limit)
    return uavfog.mission(TINY, "global", assign="ran", stop_options=options, seed=0, time_limit=time_limit)


# ---------------------------------------------------------------------------------------
# every field has a range
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("owner, key, f, required", CASES, ids=[f"{c[0][0]}:{c[1]}" for c in CASES])
def test_every_field_declares_what_it_accepts(owner, key, f, required):
    assert accepted(f), f"{owner[0]}: {key} declares no range"
    numeric = f.type in ("int", "float", "int | None", "float | None") or isinstance(default_of(f), (int, float))
    if numeric and not isinstance(default_of(f), bool):
        assert f.metadata.get("range") is not None or f.metadata.get("rules"), f"{owner[0]}: {key} has no numeric range"
    assert outside(key, f, required), f"{owner[0]}: no out-of-range value of {key} is known: add it to RULE_VIOLATIONS"


# ---------------------------------------------------------------------------------------
# out of range: refused, naming the key (API for all, CLI for a sample)
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("owner, key, f, required", CASES, ids=[f"{c[0][0]}:{c[1]}" for c in CASES])
def test_every_value_outside_the_range_is_refused_naming_the_key(owner, key, f, required):
    _, kind, name, cls = owner
    for value in outside(key, f, required):
        with pytest.raises(InputError, match=f"{key.replace('.', '[.]')}\\b") as caught:
            through_api(kind, name, {key: value})
        assert "\n" not in str(caught.value)


def _nested(key: str, value) -> dict:
    head, _, rest = key.partition(".")
    return {head: _nested(rest, value) if rest else value}


@pytest.mark.parametrize("owner", OWNERS, ids=[o[0] for o in OWNERS])
def test_constructing_the_dataclass_checks_the_same_ranges(owner):
    """``Settings(...)`` in Python (no option parsing) refuses what ``--option`` refuses."""
    cls = owner[3]
    for key, f, required in leaves(cls):
        for value in outside(key, f, required):
            head, _, rest = key.partition(".")
            with pytest.raises(InputError):
                if rest:
                    group = default_of(next(g for g in dataclasses.fields(cls) if g.name == head))
                    cls(**{head: _replaced(group, rest, value)})
                else:
                    cls(**{head: value})


def _replaced(group, key: str, value):
    head, _, rest = key.partition(".")
    inner = getattr(group, head)
    return dataclasses.replace(group, **{head: _replaced(inner, rest, value) if rest else value})


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("ranges") / "s.json"
    sc.save(TINY, path)
    return str(path)


def assert_refused(code: int, out: str, err: str, *fragments: str) -> None:
    assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith("uavfog: error: "), (code, err)
    for fragment in fragments:
        assert fragment in err, err


#: Failures as reported (a traceback, exit 1, "raised ValueError" or a run past its limit),
#: each refused up front; old keys name the new one.
REPRODUCTIONS = [
    (["solve", "{s}", "--method", "pso", "--option", "n_particles=-3"], ["--option: n_particles", "[1, 100000]"]),
    (["solve", "{s}", "--method", "pso", "--option", "n_particles=0"], ["n_particles", "[1, 100000]"]),
    (["solve", "{s}", "--method", "pso", "--option", "n_particles=1000000000000"], ["n_particles"]),
    (["solve", "{s}", "--method", "ca", "--option", "n_particles=1000000000000"], ["n_particles"]),
    (["solve", "{s}", "--method", "ga", "--option", "pop_size=1000000000000"], ["pop_size"]),
    (["solve", "{s}", "--method", "ga", "--option", "tournament_size=1000000000000"], ["tournament_size"]),
    (["solve", "{s}", "--method", "relax", "--option", "n_levels=1000000000000"], ["n_levels"]),
    (["solve", "{s}", "--method", "relax", "--option", "n_channel_cuts=1000000000000"], ["n_channel_cuts"]),
    (["solve", "{s}", "--method", "relax", "--option", "n_conic_cuts=1000000000000"], ["n_conic_cuts"]),
    (["solve", "{s}", "--method", "exact", "--option", "relax.n_levels=1000000000000"], ["relax.n_levels"]),
    (["solve", "{s}", "--method", "best", "--option", "relax.n_channel_cuts=1000000000000"], ["relax.n_channel_cuts"]),
    (["solve", "{s}", "--method", "nlp", "--option", "extra_starts=1000000000000"], ["extra_starts", "[0, 100]"]),
    (["solve", "{s}", "--method", "relax", "--option", "solver=NOSUCH"], ["solver", "CLARABEL"]),
    (["plan", "{s}", "--planner", "aco", "--option", "termination.max_iterations=-1"], ["termination.max_iterations"]),
    (["plan", "{s}", "--planner", "aco", "--option", "max_iterations=-1"], ["did you mean termination.max_iterations?"]),
    (["plan", "{s}", "--planner", "aco", "--option", "heuristic_weight=0"], ["heuristic_weight", "[1, 20]"]),
    (["plan", "{s}", "--planner", "aco", "--option", "ph0=1e308"], ["ph0"]),
    (["mission", "{s}", "--stop-option", "n_levels=0"], ["--stop-option: n_levels"]),
    (["mission", "{s}", "--stop-option", "n_levels=-1"], ["--stop-option: n_levels"]),
    (["mission", "{s}", "--stop-option", "n_dual_levels=0"], ["--stop-option: n_dual_levels"]),
    (["mission", "{s}", "--stop", "global", "--stop-option", "n_dual_levels=0"], ["n_dual_levels"]),
    (["solve", "{s}", "--method", "pso", "--option", "patience=10"], ["did you mean termination.patience?"]),
    (["solve", "{s}", "--method", "ga", "--option", "time_limit=5"], ["did you mean termination.time_limit?"]),
    (["solve", "{s}", "--method", "pso", "--option", "termination.time_limit=0"], ["termination.time_limit"]),
    (["solve", "{s}", "--method", "pso", "--time-limit", "0"], ["--time-limit", "(0, 1e9]"]),
]
#: A time limit <= 0 through the settings of every method and stop that accepted one.
NON_POSITIVE_LIMITS = [(["solve", "{s}", "--method", m, "--option", f"termination.time_limit={v}"],
                        ["termination.time_limit", "(0, 1e9]"]) for m in ("relax", "exact", "nlp", "best") for v in (0, -1)]
NON_POSITIVE_LIMITS += [(["plan", "{s}", "--planner", "aco", "--option", "termination.time_limit=-1"], ["termination.time_limit"]),
                        (["mission", "{s}", "--stop", "global", "--stop-option", "termination.time_limit=0"],
                         ["--stop-option: termination.time_limit"]),
                        (["mission", "{s}", "--stop", "global", "--stop-option", "time_limit=-1"],
                         ["did you mean termination.time_limit?"])]


@pytest.mark.parametrize("argv, fragments", REPRODUCTIONS + NON_POSITIVE_LIMITS,
                         ids=[" ".join(a[2:]) for a, _ in REPRODUCTIONS + NON_POSITIVE_LIMITS])
def test_cli_refuses_with_one_line_naming_the_key(tiny_file, argv, fragments):
    assert_refused(*run_cli(*[a.format(s=tiny_file) for a in argv], "--json"), *fragments)


# ---------------------------------------------------------------------------------------
# what a setting allocates, on this problem
# ---------------------------------------------------------------------------------------


def test_an_in_range_population_too_large_for_the_batch_is_refused_before_any_work(tmp_path):
    """n_particles = 10^5 is in range; times the 5,415 genes of a K = 1000 batch it is
    above 2^28 entries, refused up front (it used to end in a MemoryError)."""
    scen = make_scenario("paper", 1, K=1000)
    genes = 5 * scen.n_tasks + 2 * scen.K
    assert 100_000 * genes > MAX_ENTRIES >= 40 * genes  # the default fits, the top of the range does not
    path = tmp_path / "k1000.json"
    sc.save(scen, path)
    assert_refused(*run_cli("solve", path, "--method", "pso", "--option", "n_particles=100000", "--json"),
                   "n_particles", "2^28")
    assert_refused(*run_cli("mission", path, "--assign", "ga", "--assign-option", "pop_size=100000", "--json"),
                   "pop_size", "2^28")


def test_ants_times_cells_above_the_cap_are_refused():
    grid = load_map("Boston_0_256")
    with pytest.raises(InputError, match="n_ants.*2\\^28"):
        uavfog.plan(grid, "aco", start=(4, 4), goal=(200, 200), options={"n_ants": 10_000})


def load_map(name: str):
    from formulations.core.grid import load_movingai
    from formulations.data import movingai_map

    return load_movingai(movingai_map(name))


# ---------------------------------------------------------------------------------------
# in range: computes (the ends of every range, then values hypothesis draws)
# ---------------------------------------------------------------------------------------


def iterative(cls) -> bool:
    """Settings whose termination has an iteration budget: they get a short time limit, so
    a budget of 10^9 iterations ends."""
    return any(f.name == "termination" and f.metadata.get("uses") in (CONVERGING, BUDGETED)
               for f in dataclasses.fields(cls))


#: Time limits of the in-range runs: short for iterative methods (their budgets of 10^9
#: iterations end by it) and the missions (10^4 bound levels over every region), none for
#: the others. A limit too short for a method's set-up is exit 2 by design
#: (docs/interface.md section 1), so none is drawn here.
LIMIT = 1.5


def end_of(f, key: str, high: bool):
    """The low or high end of field ``f``'s range (inside an open end)."""
    rng = f.metadata.get("range")
    if rng is not None and rng.choices:
        return rng.choices[-1 if high else 0]
    if rng is not None:
        end = rng.hi if high else rng.lo
        if rng.integer:
            return int(end)
        return math.nextafter(end, math.inf) if (rng.lo_open and not high) else float(end)
    return {"bounds": BOUNDS if high else ("cheap",), "jobs": max_jobs() if high else 1, "site": None,
            "solver": "CLARABEL"}.get(key.rsplit(".", 1)[-1], high if isinstance(default_of(f), bool) else None)


def in_range_options(cls, pick) -> dict:
    """Options with every key but the time limit set by ``pick(key, field, required)``."""
    return {key: pick(key, f, required) for key, f, required in leaves(cls) if not key.endswith("time_limit")}


def assert_computes(owner, values: dict) -> None:
    _, kind, name, cls = owner
    limit = LIMIT if iterative(cls) or kind in ("stop", "stream") else None
    result = through_api(kind, name, values, time_limit=limit)
    allowed = PATH_STATUSES if kind == "planner" else STATUSES
    assert result.status in allowed and result.status != "error", (owner[0], values, result.status, result.message)


@pytest.mark.parametrize("high", [False, True], ids=["low", "high"])
@pytest.mark.parametrize("owner", OWNERS, ids=[o[0] for o in OWNERS])
def test_the_ends_of_every_range_compute(owner, high):
    assert_computes(owner, in_range_options(owner[3], lambda key, f, required: end_of(f, key, high)))


def drawn(key: str, f, required: bool):
    """A hypothesis strategy over field ``f``'s accepted values."""
    rng = f.metadata.get("range")
    leaf = key.rsplit(".", 1)[-1]
    if rng is not None and rng.choices:
        inner = st.sampled_from(rng.choices)
    elif rng is not None and rng.integer:
        inner = st.integers(int(rng.lo), int(rng.hi))
    elif rng is not None:
        inner = st.floats(rng.lo, rng.hi, exclude_min=rng.lo_open, allow_nan=False)
    elif isinstance(default_of(f), bool):
        inner = st.booleans()
    else:
        inner = {"bounds": st.lists(st.sampled_from(BOUNDS), min_size=1, max_size=3).map(tuple),
                 "jobs": st.integers(1, max_jobs()),
                 "site": st.lists(st.integers(0, 2), min_size=TINY.n_tasks, max_size=TINY.n_tasks).map(tuple),
                 "solver": st.just("CLARABEL")}[leaf]
    return inner if required or not f.metadata.get("none") else st.one_of(st.none(), inner)


def _draw_and_compute(owner, data) -> None:
    values = {key: data.draw(drawn(key, f, required), label=key) for key, f, required in leaves(owner[3])
              if not key.endswith("time_limit")}
    try:
        owner[3](**_grouped(owner[3], values))
    except SettingError as exc:
        ruled = {key for key, f, _ in leaves(owner[3]) if f.metadata.get("rules")} | _nested_rule_keys(owner[3])
        assume(exc.key not in ruled)  # a rule between fields (n_elites < pop_size), not a range
        raise
    assert_computes(owner, values)


def _grouped(cls, values: dict):
    out = {}
    for key, value in values.items():
        head, _, rest = key.partition(".")
        if rest:
            group = out.get(head) or default_of(next(g for g in dataclasses.fields(cls) if g.name == head))
            out[head] = _replaced(group, rest, value)
        else:
            out[head] = value
    return out


def _nested_rule_keys(cls) -> set:
    return {r.key for f in dataclasses.fields(cls) for r in f.metadata.get("rules", ()) if r.key}


FEW = settings(max_examples=3, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
MANY = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))


@pytest.mark.parametrize("owner", OWNERS, ids=[o[0] for o in OWNERS])
@FEW
@given(data=st.data())
def test_values_in_range_compute(owner, data):
    _draw_and_compute(owner, data)


@pytest.mark.slow
@pytest.mark.parametrize("owner", OWNERS, ids=[o[0] for o in OWNERS])
@MANY
@given(data=st.data())
def test_values_in_range_compute_deep(owner, data):
    _draw_and_compute(owner, data)


# ---------------------------------------------------------------------------------------
# one time limit, one meaning of 0 and None
# ---------------------------------------------------------------------------------------


def test_one_check_of_a_time_limit_for_every_door():
    assert check_time_limit(None) is None and check_time_limit(2) == 2.0
    for bad in (0, 0.0, -1, math.inf, math.nan, True, "1", 2e9):
        with pytest.raises(InputError, match="^limit: "):
            check_time_limit(bad, "limit")
        with pytest.raises(InputError, match="termination.time_limit"):
            uavfog.solve(TINY, "relax", options={"termination.time_limit": bad})
        with pytest.raises(InputError, match="^time_limit: "):
            uavfog.solve(TINY, "pso", time_limit=bad)


def test_a_method_without_a_time_limit_says_so():
    with pytest.raises(InputError, match="method 'ran' takes no time limit"):
        uavfog.solve(TINY, "ran", time_limit=1.0)
    assert_refused(*run_cli("solve", "-", "--method", "ran", "--time-limit", "1"), "--time-limit", "no time limit")


def test_criteria_a_method_does_not_read_are_refused():
    from heuristics.paths import aco

    with pytest.raises(InputError, match="termination.patience: not used"):
        aco.AcoSettings(termination=Termination(max_iterations=5, patience=3))
    with pytest.raises(InputError, match="unknown setting termination.patience of method 'aco'"):
        uavfog.plan(TINY, "aco", options={"termination.patience": 3})


def test_the_settings_table_in_the_docs_is_the_code_s():
    script = load_script("settings_table")
    doc = script.DOC.read_text()
    assert doc.count(script.BEGIN) == 1 and doc.count(script.END) == 1
    assert script.with_table(doc) == doc, "docs/interface.md is out of date: run python scripts/settings_table.py"


def test_the_default_budgets_are_the_papers():
    """Composing the termination changed no default: PSO/CA/GA 100 iterations with the
    paper's xi = 0.01 over 5, ACO 200, NLP 500 per start, OMPL 20,000 checks."""
    from formulations.assignment import nlp
    from heuristics.assignment import ca, ga, pso
    from heuristics.paths import aco, ompl

    swarm = Termination(max_iterations=100, patience=5, xi=0.01)
    assert pso.PsoSettings().termination == ca.CaSettings().termination == ga.GaSettings().termination == swarm
    assert aco.AcoSettings().termination == Termination(max_iterations=200)
    assert nlp.NlpSettings().termination == Termination(max_iterations=500)
    assert ompl.OmplSettings().termination == Termination(max_iterations=20_000)


def test_an_iteration_budget_that_ends_every_ipopt_start_still_answers():
    """NLP with IPOPT's budget at 1 iteration (in range) answers the best certified
    candidate, status feasible and a message saying so (it was status error)."""
    res = uavfog.solve(TINY, "nlp", options={"termination.max_iterations": 1}, seed=0)
    assert res.status == "feasible" and "iteration budget" in res.message
    assert all(s == "Maximum_Iterations_Exceeded" for s in res.info["ipopt_status"])
    assert res.objective == pytest.approx(float(uavfog.evaluate(TINY, res).objective), rel=1e-12)


def test_fixed_sites_need_one_site_per_task():
    with pytest.raises(InputError, match=f"site: one site per task \\({TINY.n_tasks}\\)"):
        uavfog.solve(TINY, "nlp", options={"site": [0] * (TINY.n_tasks + 1)})


def test_fixed_sites_beyond_the_scenarios_uavs_are_refused():
    """The settings take a fleet's ``2U + 1`` site codes; the solve refuses those beyond this
    scenario's UAVs (3 is UAV 1, which a one-UAV scenario has not)."""
    with pytest.raises(InputError, match="site: 3 is not one of the fleet's 2U \\+ 1 = 3 sites"):
        uavfog.solve(TINY, "nlp", options={"site": [3] + [0] * (TINY.n_tasks - 1)})


def test_a_newly_registered_method_is_covered_without_editing_this_file():
    """The toy plug-in (tests/toy_method.py), registered, is among the owners and its
    setting refuses what lies outside its range."""
    spec = registry.MethodSpec(name="toy-ranges", kind="assignment", module="tests.toy_method", settings="ToySettings")
    registry.register(spec)
    try:
        toy = next(o for o in owners() if o[2] == "toy-ranges")
        for key, f, required in leaves(toy[3]):
            for value in outside(key, f, required):
                with pytest.raises(InputError, match=key):
                    through_api("assignment", "toy-ranges", {key: value})
        assert_computes(toy, in_range_options(toy[3], lambda key, f, required: end_of(f, key, True)))
    finally:
        registry.unregister("assignment", "toy-ranges")
