"""Fuzzing the command line: hostile scenario files, decision files and ``--set``
values, run in-process through ``compare.cli.main``. Every case must end with exit code 0,
2 or 3, and a non-zero exit with exactly one line ``uavfog: error: ...`` on stderr: never
exit 1, a traceback or a hang.

Two hypothesis profiles: ``FAST`` (the default run, well under a minute) and ``DEEP``
(``-m slow``: more cases and the slower methods on every accepted scenario).
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

from compare.cli import main
from formulations.core import scenario as sc
from formulations.core.model import Params
from tests.support import run_cli

settings.register_profile("fuzz-fast", max_examples=40, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("fuzz-deep", max_examples=400, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
FAST, DEEP = settings.get_profile("fuzz-fast"), settings.get_profile("fuzz-deep")

#: A tiny world: 2 MDs on an 8x8 grid, so every accepted case solves in milliseconds.
TINY_WORLD = {"K": 2, "G": 8, "N_o_min": 3, "N_o_max": 6}
BASE = sc.to_json_dict(sc.generate(sc.preset_params("small", TINY_WORLD), 4))
#: ``TINY_WORLD`` as ``uavfog scenario`` options.
TINY_SETS = [a for key, value in TINY_WORLD.items() for a in ("--set", f"{key}={value}")]
_DECISION_KEYS = ("site", "channels", "p_md", "f_md", "p_uav", "f_uav")


def fuzz_cli(*argv) -> tuple[int, str, str]:
    """``run_cli`` with its exit code counted in hypothesis's statistics."""
    code, out, err = run_cli(*argv)
    if currently_in_test_context():
        event(f"{argv[0]} exit {code}")  # the exit-code mix, in --hypothesis-show-statistics
    return code, out, err


def assert_clean(code: int, out: str, err: str) -> None:
    assert "Traceback" not in err, err
    assert code in (0, 2, 3), err
    if code:
        assert out == "" and err.count("\n") == 1 and err.startswith("uavfog: error: "), err
    else:
        assert out, err


# ----- hostile values ------------------------------------------------------------------

_NUMBERS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=64),
    st.sampled_from([0, -1, 1, 2**63, 10**30, -(10**30), 1e308, -1e308, 1e-308, 5e-324, 0.5, 1e12]),
    st.integers(min_value=-(10**20), max_value=10**20),
)
#: Spliced into the text: non-JSON constants, and integer literals beyond float64 (or beyond
#: Python's 4300-digit int parsing limit).
_RAW = st.sampled_from(["NaN", "Infinity", "-Infinity", "1" + "0" * 400, "-" + "9" * 5000, "1e400"])
_DEEP = st.integers(min_value=1, max_value=3000).map(lambda d: json.loads("[" * min(d, 900) + "]" * min(d, 900)))
VALUES = st.one_of(_NUMBERS, st.none(), st.booleans(), st.text(max_size=5), st.just([]), st.just({}),
                   st.lists(_NUMBERS, max_size=3), _DEEP)


def _paths(obj, prefix=()):
    """Every (container path, key) of a JSON value, lists sampled at their first two entries."""
    items = obj.items() if isinstance(obj, dict) else enumerate(obj[:2]) if isinstance(obj, list) else ()
    for key, value in items:
        yield prefix, key
        yield from _paths(value, prefix + (key,))


SCENARIO_FIELDS = list(_paths(BASE))


@st.composite
def mutated(draw, base: dict, fields: list):
    """``base`` (a deep copy) with 1-3 mutations, each at one field: delete it, change its
    value (type change, out of range, non-finite, deep nesting), or add an unknown key;
    then, rarely, the whole text nested deeply. Returns the JSON text."""
    obj = json.loads(json.dumps(base))
    raw = []
    for _ in range(draw(st.integers(1, 3))):
        prefix, key = draw(st.sampled_from(fields))
        parent = obj
        try:
            for k in prefix:
                parent = parent[k]
            parent[key]
        except (KeyError, IndexError, TypeError):
            continue
        if not isinstance(parent, (dict, list)):  # an earlier mutation replaced the container
            continue
        action = draw(st.sampled_from(["delete", "value", "value", "raw", "extra"]))
        if action == "delete":
            del parent[key]
        elif action == "value":
            parent[key] = draw(VALUES)
        elif action == "raw":
            marker = f"@@RAW{len(raw)}@@"
            raw.append(draw(_RAW))
            parent[key] = marker
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=4))] = draw(VALUES)
    text = json.dumps(obj)
    for k, constant in enumerate(raw):
        text = text.replace(f'"@@RAW{k}@@"', constant)
    if draw(st.integers(0, 20)) == 0:
        depth = draw(st.integers(1000, 100_000))
        text = "[" * depth + text + "]" * depth
    return text


# ----- scenario files --------------------------------------------------------------------


def _fuzz_scenario(text: str, methods: tuple[str, ...]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.json"
        path.write_text(text)
        for method in methods:
            assert_clean(*fuzz_cli("solve", path, "--method", method, "--seed", "0", "--json"))


@FAST
@given(mutated(BASE, SCENARIO_FIELDS))
def test_fuzz_scenario_files(text):
    _fuzz_scenario(text, ("ran",))


@pytest.mark.slow
@DEEP
@given(mutated(BASE, SCENARIO_FIELDS))
def test_fuzz_scenario_files_deep(text):
    _fuzz_scenario(text, ("ran", "ga", "relax", "exact"))


# ----- decision files --------------------------------------------------------------------

with tempfile.TemporaryDirectory() as _tmp:
    _scen = Path(_tmp) / "s.json"
    _scen.write_text(json.dumps(BASE))
    _code, _out, _err = fuzz_cli("solve", _scen, "--method", "ran", "--seed", "1", "--json")
    assert _code == 0, _err
    DECISION = json.loads(_out)["decision"]
DECISION_FIELDS = list(_paths(DECISION))
PARTIAL = {**DECISION, "site": [[0.2, 0.3, 0.5] for _ in DECISION["site"]]}
PARTIAL_FIELDS = list(_paths(PARTIAL))


def _fuzz_decision(text: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        scen, dec = Path(tmp) / "s.json", Path(tmp) / "d.json"
        scen.write_text(json.dumps(BASE))
        dec.write_text(text)
        assert_clean(*fuzz_cli("evaluate", scen, dec, "--json"))


@FAST
@given(st.one_of(mutated(DECISION, DECISION_FIELDS), mutated(PARTIAL, PARTIAL_FIELDS)))
def test_fuzz_decision_files(text):
    _fuzz_decision(text)


@pytest.mark.slow
@DEEP
@given(st.one_of(mutated(DECISION, DECISION_FIELDS), mutated(PARTIAL, PARTIAL_FIELDS)))
def test_fuzz_decision_files_deep(text):
    _fuzz_decision(text)


# ----- --set values ----------------------------------------------------------------------

_SET_TEXT = st.one_of(
    _NUMBERS.map(lambda v: json.dumps(v) if not isinstance(v, float) or math.isfinite(v) else str(v)),
    st.sampled_from(["nan", "inf", "-inf", "NaN", "Infinity", "true", "null", '"x"', "[1]", "{}", "", "1e999",
                     "1" + "0" * 400, "9" * 5000, "[" * 5000,
                     "distance", "nlos", "0x10", " 1"]),
    st.text(max_size=6),
)


def _tiny_scenario(pairs: list[tuple[str, str]], path: Path) -> tuple[int, str, str]:
    """``uavfog scenario`` of the tiny world with ``--set KEY=VALUE`` of ``pairs`` into ``path``
    (a clean exit checked)."""
    sets = [a for key, value in pairs for a in ("--set", f"{key}={value}")]
    code, out, err = fuzz_cli("scenario", "--preset", "small", "--seed", "1", *TINY_SETS, *sets, "--out", path, "--json")
    assert_clean(code, out, err)
    return code, out, err


def _fuzz_set(pairs: list[tuple[str, str]], methods: tuple[str, ...]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.json"
        code, _, _ = _tiny_scenario(pairs, path)
        if code == 0:
            for method in methods:
                assert_clean(*fuzz_cli("solve", path, "--method", method, "--seed", "0", "--json"))


_PAIRS = st.lists(st.tuples(st.sampled_from(Params.names()), _SET_TEXT), min_size=1, max_size=3)


@FAST
@given(_PAIRS)
def test_fuzz_set_values(pairs):
    _fuzz_set(pairs, ("ran",))


@pytest.mark.slow
@DEEP
@given(_PAIRS)
def test_fuzz_set_values_deep(pairs):
    _fuzz_set(pairs, ("ran", "ga", "relax", "exact"))


# ----- accepted extremes: values inside the documented ranges must compute ---------------


@st.composite
def _edge(draw, name: str):
    """A value of ``name``'s accepted range: an end, just inside an open end, or between."""
    rng = sc.RANGES[name]
    if rng.choices:
        return json.dumps(draw(st.sampled_from(rng.choices)))
    lo = rng.lo * (1 + 1e-9) + (1e-300 if rng.lo == 0 else 0) if rng.lo_open else rng.lo
    value = draw(st.one_of(st.sampled_from([lo, rng.hi]), st.floats(min_value=lo, max_value=rng.hi)))
    return str(int(value)) if rng.integer else repr(float(value))


_NOT_SHAPE = sorted(set(sc.RANGES) - {"K", "G", "N_o_min", "N_o_max", "lam", "S"})  # the tiny world stays tiny
_EDGE_PAIRS = st.lists(st.sampled_from(_NOT_SHAPE).flatmap(lambda n: st.tuples(st.just(n), _edge(n))),
                       min_size=1, max_size=4, unique_by=lambda p: p[0])


def _unordered(pairs) -> list[str]:
    """The parameters of ``pairs`` whose ``ORDERED_PAIRS`` rule (lower <= upper) they break,
    against the tiny world's other values: the one rule between two in-range values."""
    values = {**sc.preset_params("small", TINY_WORLD).__dict__, **{k: json.loads(v) for k, v in pairs}}
    return [name for lo, hi in sc.ORDERED_PAIRS if values[lo] > values[hi] for name in (lo, hi)]


def _sparse_cluster(pairs, err: str) -> bool:
    """The documented refusal of a draw, not of a range: a ``clustered`` layout whose
    ``cluster_sigma`` leaves a parent in an obstacle no free cell within reach."""
    return dict(pairs).get("md_layout") == '"clustered"' and err.startswith("uavfog: error: params.cluster_sigma:")


def _fuzz_accepted(pairs: list[tuple[str, str]], methods: tuple[str, ...]) -> None:
    """In-range values compute: the scenario is written (exit 0) unless they break an order
    rule, then the refusal names it; every method then solves it (exit 0)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.json"
        code, _, err = _tiny_scenario(pairs, path)
        broken = _unordered(pairs)
        if broken:
            assert code == 2 and any(name in err for name in broken), err
            return
        if code == 2 and _sparse_cluster(pairs, err):
            return
        assert code == 0, err
        for method in methods:
            code, out, err = fuzz_cli("solve", path, "--method", method, "--seed", "0", "--json")
            assert code == 0, (method, err)


@FAST
@given(_EDGE_PAIRS)
def test_fuzz_accepted_extremes(pairs):
    _fuzz_accepted(pairs, ("ran",))


@pytest.mark.slow
@DEEP
@given(_EDGE_PAIRS)
def test_fuzz_accepted_extremes_deep(pairs):
    _fuzz_accepted(pairs, ("ran", "ga", "relax", "exact"))
