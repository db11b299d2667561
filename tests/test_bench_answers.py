"""Outside answers to the benchmark set (docs/bench.md "Export and answer format"): read as
strictly as ``uavfog evaluate`` reads a decision, every bad answer a row saying why (never
a failed command), the forms MATLAB's and Octave's ``jsonencode`` write accepted, the
leaderboard in percent, the export one value per field.

Oracles: ``uavfog evaluate``'s own words on the same file; the certified bound (no answer
judged feasible may beat it); the list form of the same decision; the index's JSON.
"""

from __future__ import annotations

import copy
import csv
import json
import math
import statistics
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from compare.benchset import board, release
from compare.benchset.kinds import certificate_answer, judge
from compare.benchset.export import CSV_FIELDS
from compare.benchset.instances import build_scenario
from compare.benchset.score import score
from compare.cli import main
from compare.store import Store
from compare.testing import make_scenario
from formulations.core import scenario as scenario_io
from formulations.core.errors import InputError
from formulations.core.model import FIELD_BOUNDS, SITE_LETTERS, decision_from_json, evaluate, unit_notes

ENTRIES = release.load()
BY_ID = release.by_id(ENTRIES)
#: One instance of each kind: the answers the fuzz tests mutate.
KINDS = [BY_ID[i] for i in ("paper-s0-start", "mission-uniform-s700", "path-Berlin_0_256-r464")]


def answer_of(entry) -> dict:
    """The certificate's answer as a fresh object (its lists are not the certificate's)."""
    return json.loads(answer_text(entry))


def answer_text(entry) -> str:
    return json.dumps(certificate_answer(entry))


def write_answers(folder: Path, texts: dict) -> Path:
    """``{id: text or bytes}`` as answer files in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    for key, text in texts.items():
        path = folder / f"{key}.json"
        path.write_bytes(text) if isinstance(text, bytes) else path.write_text(text)
    return folder


def small_set(path: Path, entries) -> Path:
    path.write_text(release.dumps(list(entries), built={}))
    return path


def score_cli(set_file: Path, answers: Path, out: Path) -> tuple[int, list[dict]]:
    code = main(["bench", "score", "--set", str(set_file), "--answers", str(answers), "--out", str(out), "--json"])
    rows = json.loads((out / "rows.json").read_text()) if code == 0 else []
    return code, rows


def error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    return err.removeprefix("uavfog: error: ")


# ---------------------------------------------------------------------------------------
# One reader of a decision: what evaluate refuses, score refuses in the same words
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("edit", [
    lambda t: t.replace("0.07", "NaN", 1),
    lambda t: t.replace("0.07", "Infinity", 1),
    lambda t: t[:-1] + ', "decision": 5}',
    lambda t: t.replace('{"site"', '{"p_md": [], "site"', 1),
], ids=["NaN", "Infinity", "repeated-key", "repeated-inner-key"])
def test_score_refuses_what_evaluate_refuses_in_its_words(edit, tmp_path, capsys):
    entry = KINDS[0]
    answers = write_answers(tmp_path / "answers", {entry.instance.id: edit(answer_text(entry))})
    scen = tmp_path / "scen.json"
    scenario_io.save(build_scenario(entry.instance.recipe), scen)
    assert main(["evaluate", str(scen), str(answers / f"{entry.instance.id}.json")]) == 2
    refused = error_line(capsys)
    (row,) = score([entry], answers, "hand")
    assert row.reason == f"malformed: {refused}" and row.objective is None


HUGE = "9" * 400


#: One edit per instance, each putting an integer too large for a float (or for int64) in
#: the answer: the command still exits 0, with a row saying why for each.
HUGE_EDITS = {
    "paper-s1-start": lambda a: a["decision"].__setitem__("channels", [10**400] * len(a["decision"]["channels"])),
    "paper-s2-start": lambda a: a["decision"].__setitem__("f_md", [2**1100] * len(a["decision"]["f_md"])),
    "paper-s3-start": lambda a: a["decision"].__setitem__(
        "site", [[0, 10**400, 0]] + [[1, 0, 0]] * (len(a["decision"]["site"]) - 1)),
    "path-Berlin_0_256-r464": lambda a: a["path"].__setitem__(3, [2**63, 0]),
    "path-Berlin_0_256-r581": lambda a: a["path"].__setitem__(0, [10**400, 5]),
    "mission-uniform-s700": lambda a: a.__setitem__("stop_cell", [2**63, 2**64]),
    "mission-uniform-s701": lambda a: a.__setitem__("time_s", 10**400),
}


def test_a_huge_integer_is_a_row_with_a_reason_not_a_failed_command(tmp_path):
    entries = [BY_ID[i] for i in HUGE_EDITS]
    texts = {}
    for entry in entries:
        answer = answer_of(entry)
        HUGE_EDITS[entry.instance.id](answer)
        texts[entry.instance.id] = json.dumps(answer)
    code, rows = score_cli(small_set(tmp_path / "set.json", entries), write_answers(tmp_path / "a", texts), tmp_path / "o")
    assert code == 0 and [r["id"] for r in rows] == list(HUGE_EDITS)
    for row in rows:
        assert not row["feasible"] and row["reason"].startswith(("malformed: ", "infeasible: ")), row


def test_the_python_reader_refuses_an_integer_too_large_for_a_float():
    scen = make_scenario("small", 1)
    n, K = scen.n_tasks, scen.K
    obj = {"site": ["MD"] * n, "channels": [0] * n, "p_md": [0] * K, "f_md": [10**400] * K, "p_uav": [0] * n,
           "f_uav": [0] * n}
    with pytest.raises(InputError, match=r"decision\.f_md: must hold finite numbers"):
        decision_from_json(obj, scen)


# ---------------------------------------------------------------------------------------
# time_s
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("raw, expected", [
    ("-5", None), ("1e999", None), ('"fast"', None), ("true", None), ("[1]", None),
    ("3.5", 3.5), ("0", 0.0), ("null", "none"), ("[]", "none"),
])
def test_time_s_is_a_finite_number_of_seconds_or_none(raw, expected, tmp_path):
    entry = KINDS[0]
    text = answer_text(entry)[:-1] + f', "time_s": {raw}}}'
    (row,) = score([entry], write_answers(tmp_path, {entry.instance.id: text}), "hand")
    if expected is None:  # malformed: named as such, no value
        assert row.reason.startswith("malformed: time_s: ") and row.objective is None and row.time_s is None
    else:
        assert row.feasible and row.time_s == (None if expected == "none" else expected)


# ---------------------------------------------------------------------------------------
# Fuzz: any mutation of an answer is a row with a reason, never a failed command
# ---------------------------------------------------------------------------------------

#: Values a mutation puts anywhere in an answer.
ODD_VALUES = [None, [], {}, "", "MD", "M", "MMUD", "x", True, False, 0, -1, -5.0, 0.5, 1e308, 5e-324, 2**63,
              -(2**63), 10**400, [0, 0], [2**63, 0], [-1, -1], [[1, 2, 3]], [None], [0.5, 0.5, 0.0], {"site": []}]
#: Text edits a mutation applies to the written JSON.
TEXT_EDITS = [
    lambda t, k: t.replace("0.0", "NaN", 1),
    lambda t, k: t.replace("0.0", "-Infinity", 1),
    lambda t, k: t.replace("0.0", HUGE, 1),
    lambda t, k: t.replace("0.0", "1e999", 1),
    lambda t, k: '{"time_s": 1, ' + t[1:].replace("{", '{"time_s": 2, ', 1),
    lambda t, k: t[:k % max(len(t), 1)],
    lambda t, k: "[" * 100_000 + t,
    lambda t, k: t.encode() + b"\xff\xfe",
    lambda t, k: "",
]


@st.composite
def mutated(draw, answer):
    """An answer (an object) with up to three structural mutations, then maybe a text edit."""
    answer = json.loads(json.dumps(answer))
    for _ in range(draw(st.integers(0, 3))):
        parent, key = _random_place(draw, answer)
        action = draw(st.sampled_from(["replace", "delete", "wrap"]))
        if action == "delete" and isinstance(parent, dict):
            parent.pop(key, None)
        elif action == "wrap" and key in (parent if isinstance(parent, dict) else range(len(parent))):
            parent[key] = [parent[key]]
        elif isinstance(parent, dict) or key < len(parent):
            parent[key] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))  # later mutations may edit it
    text = json.dumps(answer)
    if draw(st.booleans()):
        text = draw(st.sampled_from(TEXT_EDITS))(text, draw(st.integers(0, 10**6)))
    return text


def _random_place(draw, node):
    """A (container, key) inside ``node``: walk down through random children."""
    parent, key = node, None
    while True:
        if isinstance(parent, dict):
            keys = sorted(parent) + ["time_s", "stop_cell", "decision", "path"]
            key = draw(st.sampled_from(keys))
        elif parent:
            key = draw(st.integers(0, len(parent) - 1))
        else:
            return parent, 0
        child = parent.get(key) if isinstance(parent, dict) else parent[key]
        if not isinstance(child, (dict, list)) or not child or draw(st.booleans()):
            return parent, key
        parent = child


def check_rows(rows, entries):
    """Every instance has its row; a feasible one has the model's value (never below the
    certified bound), an infeasible one a reason saying why."""
    assert [r["id"] for r in rows] == [e.instance.id for e in entries]
    for r, e in zip(rows, entries):
        assert r["feasible"] == (r["reason"] == ""), r
        if r["feasible"]:
            assert math.isfinite(r["objective"]) and r["objective"] >= e.certificate["bound"] * (1 - 1e-9), r
        else:
            assert r["objective"] is None and r["reason"].startswith(("malformed: ", "infeasible: ")), r
        assert r["time_s"] is None or (math.isfinite(r["time_s"]) and r["time_s"] >= 0), r


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_a_mutated_answer_is_always_a_row_with_a_reason(data):
    texts = {e.instance.id: data.draw(mutated(answer_of(e)), label=e.instance.id) for e in KINDS}
    with tempfile.TemporaryDirectory() as tmp:
        rows = score(KINDS, write_answers(Path(tmp), texts), "fuzz")
    check_rows([dict(vars(r)) for r in rows], KINDS)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_bench_score_exits_0_with_a_row_for_every_mutated_answer(data):
    """The command itself (its outputs and figure included): the arguments are sound, so
    no answer may make it exit with anything but 0 (neither 1 nor 2)."""
    texts = {e.instance.id: data.draw(mutated(answer_of(e)), label=e.instance.id) for e in KINDS}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        code, rows = score_cli(small_set(tmp / "set.json", KINDS), write_answers(tmp / "answers", texts), tmp / "out")
    assert code == 0
    check_rows(rows, KINDS)


# ---------------------------------------------------------------------------------------
# What MATLAB / Octave write
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def one_task():
    """A scenario of one MD with one task: every list of the decision has one entry."""
    seed = next(s for s in range(200) if make_scenario("small", s, K=1, lam=1.0).n_tasks == 1)
    return make_scenario("small", seed, K=1, lam=1.0)


def same_decision(a, b) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("site", "channels", "p_md", "f_md", "p_uav", "f_uav"))


def test_a_single_value_stands_for_a_list_of_one_entry(one_task):
    listed = {"site": ["UAV"], "channels": [1.0], "p_md": [0.05], "f_md": [1e9], "p_uav": [0.06], "f_uav": [1.5e9]}
    scalars = {k: v[0] for k, v in listed.items()}
    assert same_decision(decision_from_json(scalars, one_task), decision_from_json(listed, one_task))
    partial = {**listed, "site": [[0.25, 0.5, 0.25]]}
    row = {**partial, "site": [0.25, 0.5, 0.25]}  # jsonencode of a 1 x 3 matrix
    assert same_decision(decision_from_json(row, one_task), decision_from_json(partial, one_task))


def test_a_single_value_is_refused_where_more_entries_are_expected():
    scen = make_scenario("small", 1)
    n, K = scen.n_tasks, scen.K
    assert n > 1 and K > 1
    obj = {"site": ["MD"] * n, "channels": [0.0] * n, "p_md": [0.0] * K, "f_md": 1e9, "p_uav": [0.0] * n,
           "f_uav": [0.0] * n}
    with pytest.raises(InputError, match=rf"decision\.f_md: must be a list of {K} entries"):
        decision_from_json(obj, scen)
    with pytest.raises(InputError, match=r"decision\.site: must be a list"):
        decision_from_json({**obj, "f_md": [1e9] * K, "site": [0.2, 0.3, 0.5]}, scen)


def test_the_compact_site_string_of_the_set_file_is_an_answer():
    entry = KINDS[0]
    compact = entry.certificate["decision"]  # as the set file stores it: "MMUD..."
    assert isinstance(compact["site"], str) and set(compact["site"]) <= set(SITE_LETTERS)
    expanded = answer_of(entry)
    assert judge(entry.instance, {"decision": compact}) == judge(entry.instance, expanded)
    assert judge(entry.instance, {"decision": compact}).feasible
    short = {**compact, "site": compact["site"][:-1]}
    assert judge(entry.instance, {"decision": short}).reason.startswith("malformed: decision: decision.site: a site string")
    wrong = {**compact, "site": "X" + compact["site"][1:]}
    assert "'X'" in judge(entry.instance, {"decision": wrong}).reason


def test_an_empty_stop_cell_is_the_uav_start():
    entry = KINDS[1]
    answer = answer_of(entry)
    at_start = judge(entry.instance, {**answer, "stop_cell": None})
    assert judge(entry.instance, {**answer, "stop_cell": []}) == at_start
    assert judge(entry.instance, {**answer, "stop_cell": [[]]}).reason.startswith("malformed: stop_cell")


@pytest.mark.parametrize("field, scale, unit", [("f_md", 1e-9, "GHz"), ("f_uav", 1e-9, "GHz"), ("p_md", 1e3, "mW"),
                                                ("p_uav", 1e3, "mW")])
def test_a_value_in_a_prefixed_unit_is_named_with_the_unit_expected(field, scale, unit):
    entry = KINDS[0]
    answer = answer_of(entry)
    used = [k for k, v in enumerate(answer["decision"][field]) if v > 0]
    answer["decision"][field] = [v * scale for v in answer["decision"][field]]
    verdict = judge(entry.instance, answer)
    si = FIELD_BOUNDS[field][0]
    assert not verdict.feasible and f"{field} is in {si}" in verdict.reason and f"given in {unit}?" in verdict.reason
    assert f"{field}[{used[0]}] = " in verdict.reason


def test_no_unit_note_for_a_value_just_outside_its_bound():
    scen = build_scenario(KINDS[0].instance.recipe)
    decision = decision_from_json(answer_of(KINDS[0])["decision"], scen)
    over = decision.copy()
    over.f_md[:] = scen.params.f_md_max * 1.5
    ev = evaluate(scen, over, KINDS[0].instance.position())
    assert not ev.feasible and ev.violations() and unit_notes(scen, over, ev) == []


def test_the_units_of_the_bounded_fields_are_the_parameter_tables():
    units = {row.name: row.unit for row in scenario_io.PARAMETERS}
    for field, (unit, lo, hi) in FIELD_BOUNDS.items():
        assert units[lo] == units[hi] == unit, field


def test_evaluate_prints_the_unit_note(tmp_path, capsys):
    entry = KINDS[0]
    scen = tmp_path / "scen.json"
    scenario_io.save(build_scenario(entry.instance.recipe), scen)
    decision = answer_of(entry)["decision"]
    decision["f_md"] = [v / 1e9 for v in decision["f_md"]]
    (tmp_path / "d.json").write_text(json.dumps(decision))
    assert main(["evaluate", str(scen), str(tmp_path / "d.json"), "--at", ",".join(map(str, entry.instance.position())),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert not out["feasible"] and len(out["notes"]) == 1 and "f_md is in Hz" in out["notes"][0]


# ---------------------------------------------------------------------------------------
# Gaps in percent wherever people read them; fractions in JSON
# ---------------------------------------------------------------------------------------


def test_the_leaderboard_and_the_command_show_the_same_percent(tmp_path, capsys):
    texts = {e.instance.id: answer_text(e) for e in KINDS}
    assert main(["bench", "score", "--set", str(small_set(tmp_path / "set.json", KINDS)), "--answers",
                 str(write_answers(tmp_path / "a", texts)), "--out", str(tmp_path / "out")]) == 0
    shown = capsys.readouterr().out
    rows = json.loads((tmp_path / "out" / "rows.json").read_text())
    fractions = [r["gap_bound"] for r in rows]
    assert fractions == pytest.approx([e.certificate["gap"] for e in KINDS], rel=1e-9, abs=1e-15)  # JSON: fractions
    percent = f"{100 * statistics.median(fractions):.3g}", f"{100 * max(fractions):.3g}"
    table = (tmp_path / "out" / "leaderboard.md").read_text().splitlines()
    assert "median gap (%)" in table[0] and "worst gap (%)" in table[0]
    all_line = [c.strip() for c in table[-1].strip("|").split("|")]
    assert all_line[1] == "all" and tuple(all_line[4:6]) == percent
    text_line = next(ln.split() for ln in shown.splitlines() if " all " in f" {ln} ")
    assert "median gap (%)" in shown and tuple(text_line[4:6]) == percent


# ---------------------------------------------------------------------------------------
# bench run: bad --seed and --db are one line, exit 2
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("extra, flag", [(["--seed", "-1"], "--seed"), (["--db", "{tmp}"], "--db"),
                                         (["--db", "{tmp}/file/x.sqlite"], "--db")])
def test_bench_run_refuses_a_bad_seed_or_store_in_one_line(extra, flag, tmp_path, capsys):
    (tmp_path / "file").write_text("not a folder")
    extra = [x.format(tmp=tmp_path) for x in extra]
    code = main(["bench", "run", "--method", "ran", "--family", "eps", *extra, "--out", str(tmp_path / "out")])
    assert code == 2
    assert flag in error_line(capsys)


def test_a_store_that_cannot_be_opened_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="a folder, not a file"):
        Store(tmp_path)


# ---------------------------------------------------------------------------------------
# Export: one value per field, 0-based indices said
# ---------------------------------------------------------------------------------------


def test_the_export_index_has_one_value_per_field_and_a_readme(tmp_path):
    out = tmp_path / "export"
    assert main(["bench", "export", "--out", str(out), "--json"]) == 0
    index = json.loads((out / "index.json").read_text())
    with open(out / "index.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == CSV_FIELDS and {"x", "y"} <= set(CSV_FIELDS)
        table = list(reader)
    assert [r["id"] for r in table] == [r["id"] for r in index]
    for r, j in zip(table, index):
        assert all(" " not in v for v in r.values()), r
        assert (r["x"], r["y"]) == (("", "") if j["position"] is None else tuple(map(repr, j["position"])))
        for key in ("bound", "best_known", "gap"):
            assert float(r[key]) == j[key]
    readme = (out / "README.md").read_text()
    assert "0-based" in readme and "uavfog bench score" in readme and "fclose(fid)" in readme



def test_the_profile_ranks_an_answer_above_a_best_known_zero_as_never_equal():
    """A best-known value of 0 (nothing to serve) is met only by an objective of 0; a
    positive objective there never counts as within any tau, and a missing answer neither."""
    def row(method, objective):
        return board.Row(id="empty", family="f", kind="assignment", method=method, objective=objective,
                         feasible=objective is not None, bound=0.0, best_known=0.0, gap_bound=None, gap_best=None,
                         time_s=None, reason="")

    taus, rho = board.profile([row("exact", 0.0), row("worse", 0.5), row("none", None)])
    assert np.all(rho["exact"] == 1.0) and np.all(rho["worse"] == 0.0) and np.all(rho["none"] == 0.0)
    assert board.performance_ratio(3.0, 2.0) == 1.5 and board.performance_ratio(1.0, 2.0) == 1.0
