"""``--option KEY=VALUE`` reaches the method's settings, is checked against their types
(formulations.options), and the CLI's messages and human output (docs/interface.md)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from formulations import options
from compare.cli import main
from formulations import registry
from formulations.core.errors import InputError
from formulations.data import movingai_dir
from heuristics.assignment.pso import PsoSettings
from tests.support import dist_info, run_cli, run_cli_json, run_process

ROOT = Path(__file__).resolve().parents[1]



def cli_json(*argv) -> dict:
    code, obj, err = run_cli_json(*argv)
    assert code == 0, err
    return obj


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    path = tmp_path_factory.mktemp("opt") / "s.json"
    assert main(["scenario", "--preset", "small", "--seed", "5", "--out", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    path = tmp_path_factory.mktemp("opt") / "p.json"
    assert main(["scenario", "--preset", "paper", "--seed", "5", "--out", str(path)]) == 0
    return path


def assert_exit_2(code, err, *fragments):
    assert code == 2 and err.count("\n") == 1 and err.startswith("uavfog: error: "), err
    for fragment in fragments:
        assert fragment in err, err


# ---------------------------------------------------------------------------------------
# the value parser and the type checks
# ---------------------------------------------------------------------------------------


def test_values_are_json_then_python_literals_then_text():
    got = options.parse_items(["a=20", "b=0.5", "c=true", "d=null", "e=[1, 2]", "f=True", "g=(1, 2)", "h=HIGHS",
                               "t.x=1", "t.y=2"])
    assert got == {"a": 20, "b": 0.5, "c": True, "d": None, "e": [1, 2], "f": True, "g": (1, 2), "h": "HIGHS",
                   "t": {"x": 1, "y": 2}}


def test_each_field_type_is_checked():
    spec = registry.get("assignment", "pso")
    s = options.method_settings(spec, {"n_particles": 7, "inertia": 1, "partial": True, "termination": {"xi_relative": None}})
    assert (s.n_particles, s.inertia, s.partial, s.termination.xi_relative) == (7, 1.0, True, None)
    assert isinstance(s.inertia, float)
    for bad in ({"n_particles": 7.5}, {"n_particles": True}, {"inertia": "fast"}, {"partial": 1},
                {"termination": 3}, {"termination.xi_relative": "soon"}, {"inertia": float("nan")}):
        with pytest.raises(InputError):
            options.method_settings(spec, bad)


def test_a_nested_group_keeps_the_methods_own_defaults():
    spec = registry.get("assignment", "best")
    s = options.method_settings(spec, {"relax.n_levels": 20})
    assert s.relax == dataclasses.replace(spec.settings_class()().relax, n_levels=20)


def test_tuples_and_optional_fields():
    from formulations.mission.search import TdoSettings

    s = options.build(TdoSettings, {"bounds": ["cheap"], "n_levels": 8})
    assert s.bounds == ("cheap",) and s.n_levels == 8
    with pytest.raises(InputError, match="bounds"):
        options.build(TdoSettings, {"bounds": [1]})


def test_describe_flattens_nested_settings_with_their_defaults():
    rows = {i.key: (i.type, i.default) for i in options.describe(PsoSettings)}
    assert rows["n_particles"] == ("int", PsoSettings().n_particles)
    assert rows["termination.patience"] == ("int | None", PsoSettings().termination.patience)
    assert rows["termination.max_iterations"] == ("int", PsoSettings().termination.max_iterations)
    assert rows["termination.xi_relative"] == ("float | None", None)
    assert "termination" not in rows


# ---------------------------------------------------------------------------------------
# --option reaches the method
# ---------------------------------------------------------------------------------------


def test_option_changes_the_result_and_the_same_options_repeat_it(paper, capsys):
    base = cli_json("solve", paper, "--method", "pso", "--seed", "1")
    argv = ("solve", paper, "--method", "pso", "--seed", "1", "--option", "n_particles=3", "--option",
            "termination.max_iterations=2")
    small_swarm = cli_json(*argv)
    assert small_swarm["iterations"] == 2 and len(small_swarm["history"]) == 2
    assert base["iterations"] != 2
    assert small_swarm["objective"] != base["objective"]
    assert cli_json(*argv)["objective"] == small_swarm["objective"]  # same seed, same options, same answer


def test_planner_option_reaches_aco(small, capsys):
    res = cli_json("plan", small, "--planner", "aco", "--seed", "2", "--option", "termination.max_iterations=3", "--option", "n_ants=2")
    assert res["iterations"] == 3 and len(res["history"]) == 3


def test_option_octile_is_the_octile_flag(small, capsys):
    flag = cli_json("plan", small, "--planner", "exact", "--octile")
    option = cli_json("plan", small, "--planner", "exact", "--option", "octile=true")
    assert flag["path"] == option["path"] and flag["R"] == option["R"]


def test_mission_assign_option_reaches_the_assignment(paper, capsys):
    argv = ("mission", paper, "--method", "ca", "--seed", "3")
    base = cli_json(*argv)
    weak = cli_json(*argv, "--assign-option", "n_particles=1", "--assign-option", "termination.max_iterations=1")
    assert weak["S_at_stop"] != base["S_at_stop"]


@pytest.mark.parametrize("argv, fragments", [
    (["solve", "{s}", "--method", "pso", "--option", "n_particle=3"], ["unknown setting n_particle", "did you mean n_particles", "termination.patience"]),
    (["solve", "{s}", "--method", "pso", "--option", "termination.patienc=3"], ["did you mean termination.patience"]),
    (["solve", "{s}", "--method", "pso", "--option", "n_particles=many"], ["n_particles: expected int, got 'many'"]),
    (["solve", "{s}", "--method", "pso", "--option", "n_particles"], ["expected KEY=VALUE"]),
    (["solve", "{s}", "--method", "ran", "--option", "x=1"], ["takes no settings"]),
    (["plan", "{s}", "--planner", "exact", "--option", "phi=big"], ["phi: expected float"]),
    (["mission", "{s}", "--assign-option", "n_particles=0.5"], ["--assign-option: n_particles: expected int"]),
    (["mission", "{s}", "--stop-option", "jobs=0"], ["--stop-option", "jobs"]),
    (["mission", "{s}", "--stop-option", "serach=scan"], ["did you mean search"]),
    (["mission", "{s}", "--planner-option", "termination.max_iterations=2"], ["--planner-option: the straight path takes no settings"]),
])
def test_bad_options_exit_2_naming_the_key(small, capsys, argv, fragments):
    code, out, err = run_cli(*[a.format(s=small) for a in argv])
    assert_exit_2(code, err, *fragments)
    assert out == ""


# ---------------------------------------------------------------------------------------
# uavfog methods
# ---------------------------------------------------------------------------------------


def test_methods_json_lists_every_registered_method_with_its_defaults(capsys):
    listed = cli_json("methods")["methods"]
    assert [(m["kind"], m["name"]) for m in listed] == [(k, n) for k in registry.KINDS for n in registry.names(k)]
    pso = next(m for m in listed if m["name"] == "pso")
    assert {s["key"]: s["default"] for s in pso["settings"]}["termination.patience"] == PsoSettings().termination.patience
    assert set(pso["capabilities"]) == set(registry.get("assignment", "pso").capabilities)
    planners = cli_json("methods", "--kind", "planner")["methods"]
    assert {m["kind"] for m in planners} == {"planner"} and len(planners) == len(registry.names("planner"))


def test_methods_lists_the_example_plugin_from_its_entry_point(tmp_path):
    """The example's pyproject entry point, as an installed distribution would declare it."""
    dist_info(tmp_path, "uavfog-greedy-example", "0.1.0", entry_points="[uavfog.methods]\ngreedy = uavfog_greedy:SPEC\n")
    proc = run_process("-m", "uavfog", "methods", "--kind", "assignment", "--json", cwd=tmp_path,
                       paths=[ROOT / "examples" / "greedy", tmp_path], ok=True)
    greedy = next(m for m in json.loads(proc.stdout)["methods"] if m["name"] == "greedy")
    assert greedy["module"] == "uavfog_greedy" and greedy["settings"] == [
        {"key": "channel_share", "type": "float", "default": 1.0, "range": "(0, 10]"}]


def test_methods_human_output_is_a_table(capsys):
    code, out, err = run_cli("methods", "--kind", "planner")
    assert code == 0, err
    assert out.splitlines()[0].split() == ["kind", "name", "capabilities", "summary"]
    assert "<" not in out and "iterations" in out


# ---------------------------------------------------------------------------------------
# human output and messages
# ---------------------------------------------------------------------------------------


def test_human_output_shows_what_matters(small, capsys):
    res = cli_json("solve", small, "--method", "relax")
    code, out, _ = run_cli("solve", small, "--method", "relax")
    assert code == 0 and "lower bound" in out and f"{res['lower_bound']:.6g}" in out and "status       bound" in out
    best = cli_json("solve", small, "--method", "ca", "--seed", "1")
    code, out, _ = run_cli("solve", small, "--method", "ca", "--seed", "1")
    sites = [best["decision"]["site"].count(s) for s in ("MD", "UAV", "DC")]
    assert f"objective    {best['objective']:.6g}" in out and f"MD {sites[0]}, UAV {sites[1]}, DC {sites[2]}" in out
    code, out, _ = run_cli("plan", small, "--planner", "exact")
    assert "R " in out and "turns" in out and "points, from" in out
    code, out, _ = run_cli("mission", small, "--method", "ca", "--seed", "1")
    assert "stop slot" in out and "L parts" in out
    for text in (out,):
        assert "<list of" not in text and "<dict of" not in text


def test_generic_render_lays_out_nested_results():
    from compare.commands.output import render

    lines = render({"runs": {"total": 3, "failed": 0}, "figures": [{"name": "fig3", "status": "ok"}], "history": list(range(20))})
    text = "\n".join(lines)
    assert "runs:" in text and "  total   3" in text and "name  status" in text and "20 values, from 0 to 19" in text


@pytest.mark.parametrize("command", ["solve", "evaluate", "mission"])
def test_a_map_given_for_a_scenario_names_the_right_commands(capsys, command):
    map_file = movingai_dir() / "Berlin_0_256.map"
    argv = {"solve": ["solve", map_file, "--method", "ca"], "evaluate": ["evaluate", map_file, map_file],
            "mission": ["mission", map_file]}[command]
    code, out, err = run_cli(*argv)
    assert_exit_2(code, err, "Moving AI map", f"uavfog plan {map_file}", f"uavfog scenario --map {map_file}")


def test_a_typo_is_an_unknown_option_not_a_missing_one(small, capsys):
    code, _, err = run_cli("solve", small, "--metod", "ca")
    assert_exit_2(code, err, "unknown option --metod", "did you mean --method?")
    assert "required" not in err
    code, _, err = run_cli("solve", small, "--method", "ca", "--sed", "1")
    assert_exit_2(code, err, "unknown option --sed", "did you mean --seed?")
    code, _, err = run_cli("solve", small, "--meth", "ca", "--json")  # an abbreviation argparse accepts
    assert code == 0, err


def test_a_typod_command_gets_the_closest_one(capsys):
    code, _, err = run_cli("slove", "s.json")
    assert_exit_2(code, err, "unknown command 'slove'", "did you mean solve?")


def test_reproduce_summary_lists_each_figure_with_its_files_and_the_runs():
    from compare.commands.output import reproduce_summary

    obj = {"out": "o", "summary": "o/summary.json", "report": "o/report.md", "wall_time_s": 3.0,
           "runs": {"total": 5, "resumed": 2, "done": 3, "failed": 0}, "figures": {"fig3": "ok", "gap": "skipped"},
           "files": {"fig3": ["o/fig3_convergence.png", "o/fig3_convergence.csv"]}, "claims": {"ca": "holds"}}
    text = "\n".join(reproduce_summary(obj))
    assert "5 total, 3 done, 2 resumed, 0 failed" in text
    assert "fig3    ok       o/fig3_convergence.png, o/fig3_convergence.csv" in text and "gap     skipped  -" in text
    assert "ca     holds" in text and "{" not in text
