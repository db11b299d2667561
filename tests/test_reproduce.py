"""``uavfog reproduce``: the tiny profile end to end, invariants, missing methods, SIGKILL resume."""

from __future__ import annotations

import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from compare.figures import reproduce as rep
from compare import sweep
from compare.figures import FIGURES, PROFILES, Context
from compare.store import Store
from tests.support import run_process

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    summary = rep.reproduce(out, profile="tiny", progress=False)
    return out, summary


def test_files_exist_and_csvs_parse(tiny):
    out, summary = tiny
    assert (out / "summary.json").exists() and (out / "report.md").exists()
    on_disk = json.loads((out / "summary.json").read_text())
    # the file's run counts are the store's: one row per run, every run of the profile in it
    assert on_disk["runs"]["total"] == on_disk["runs"]["done"] + on_disk["runs"]["resumed"] == len(_store_rows(out))
    for name, fig in summary["figures"].items():
        assert fig["status"] == "ok", (name, fig)
        assert {Path(f).suffix for f in fig["files"]} == {".png", ".csv"}
        for f in fig["files"]:
            path = out / f
            assert path.stat().st_size > 0
            if path.suffix == ".csv":
                with open(path) as fh:
                    rows = list(csv.reader(fh))
                assert len(rows) >= 2 and all(len(r) == len(rows[0]) for r in rows)
            else:
                assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert summary["runs"]["failed"] == 0


def _stat_leaves(value) -> list[dict]:
    """The statistics (dicts with ``n``) inside a nested claim metric."""
    if "n" in value:
        return [value]
    return [leaf for inner in value.values() for leaf in _stat_leaves(inner)]


def test_every_claim_has_numbers(tiny):
    _, summary = tiny
    claims = {c["id"]: c for c in summary["claims"]}
    assert set(claims) == {"convergence", "ca", "tdo", "aco"}
    for c in claims.values():
        assert c["available"], c
        assert c["verdict"] in ("reproduced", "holds in kind", "not reproduced")
        assert c["ours"], c
        for name, metric in c["ours"].items():  # every metric has numbers, at any depth
            leaves = _stat_leaves(metric)
            assert leaves and all(x["n"] >= 1 and isinstance(x["mean"], float) for x in leaves), (c["id"], name)
    for m in ("tdo", "aco"):
        assert set(claims[m]["ours"]) >= {f"{m}_vs_ca", f"{m}_vs_better_endpoint", f"{m}_stop_fraction"}
        assert claims[m]["why"]
    assert summary["gap"]["available"] and summary["gap"]["by_method"]["best"]["n"] >= 1


def test_fig6_flight_term_is_that_of_the_slots_own_length(tiny):
    """``L(t) - S(t) = eps t E_u`` with E_u of the solve's slot length (the preset's L), not of
    the missions' ``mission_L`` slots that the TDO marks fly on."""
    from formulations.core import flight

    out, _ = tiny
    ctx = Context(profile=PROFILES["tiny"])
    assert ctx.profile.mission_L is not None and ctx.profile.mission_L != ctx.spec(0).build().params.L
    with open(out / "fig6_consumption.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["method"] != "tdo" and r["S"]]
    assert rows
    for r in rows:
        params = ctx.spec(int(r["run"])).build().params
        assert float(r["L"]) == pytest.approx(float(r["S"]) + flight.flight_energy(params, int(r["t"])), rel=1e-12)


def test_mass_section_names_every_variant(tiny):
    """Every variant of fig_mass is in the table or named as not run (never dropped silently)."""
    from compare.figures.fig_mass import VARIANTS

    _, summary = tiny
    mass = summary["mass"]
    assert mass["available"] and mass["M_preset"] > 0
    rejected = {k.split("=")[0] for k in mass["rejected"]}
    for name, (overrides, factor) in VARIANTS.items():
        if set(overrides) & rejected:
            assert name not in mass["by_variant"]
            continue
        v = mass["by_variant"][name]
        assert all(v[f"{m}_stop_fraction"]["n"] == PROFILES["tiny"].sensitivity_runs for m in ("tdo", "aco")), name
        assert 0 <= v["tdo_stop_fraction"]["min"] <= v["tdo_stop_fraction"]["max"] <= 1
    swept = [mass["M"][f"M x {f:g}"] for f in (0.1, 0.3, 1.0, 3.0, 10.0)]
    assert swept == sorted(swept) and mass["M"]["M x 1"] == mass["M_preset"]
    assert "G_over_S" in mass["layout"]["uniform"]


def test_channel_regime_from_the_store(tiny):
    """Recomputed from the raw rows: exact <= every heuristic (the exact optimum is a bound on
    the batch), sum C <= N_c, and the summary's binding counts."""
    from compare.figures.fig_channel_regime import BIND_TOL, N_CS, R_COMMS

    out, summary = tiny
    ch = summary["channels"]
    assert ch["available"] and set(ch["grid"]) == {f"{n}/{r}" for n in N_CS for r in R_COMMS}
    rows = {r["key"]: r["outputs"] for r in _store_rows(out)}
    by: dict = {}
    for tags, run in rep.figure_module("channels").runs(Context(profile=PROFILES["tiny"])).items:
        by.setdefault((tags["N_c"], tags["R_comm"], tags["run"]), {})[tags["method"]] = rows[run.key]
    n_binding = 0
    for (n_c, _, _), outs in by.items():
        assert set(outs) == {"exact", "ca", "pso", "ga"}
        for m in ("ca", "pso", "ga"):
            assert outs["exact"]["objective"] <= outs[m]["objective"] * (1 + 1e-9), m
            assert sum(outs[m]["decision"]["channels"]) <= n_c * (1 + 1e-9)
        n_binding += sum(outs["exact"]["decision"]["channels"]) >= n_c * (1 - BIND_TOL)
    assert len(by) == len(N_CS) * len(R_COMMS) * PROFILES["tiny"].channel_runs
    assert ch["pooled"]["n"] == len(by) and ch["pooled"]["n_binding"] == n_binding


def _store_rows(out):
    with Store(out / "results.sqlite") as st:
        return st.rows()


def test_invariants_from_the_store(tiny):
    """Recomputed from the raw rows, not from the summary."""
    out, summary = tiny
    rows = _store_rows(out)
    by_scenario: dict = {}
    for r in rows:
        if r["kind"] == "solve" and not r["inputs"]["where"]:
            by_scenario.setdefault(r["inputs"]["scenario_hash"], {})[r["method"]] = r["outputs"]
    checked = 0
    for outs in by_scenario.values():
        if "best" not in outs:
            continue
        lb = outs["best"]["lower_bound"]
        for m, o in outs.items():
            if o.get("objective") is not None:
                assert lb <= o["objective"] * (1 + 1e-9), (m, lb, o["objective"])
                checked += 1
        if outs.get("relax", {}).get("lower_bound") is not None:
            assert outs["relax"]["lower_bound"] <= outs["best"]["objective"] * (1 + 1e-9)
    assert checked >= 2 * 7
    missions = [r["outputs"] for r in rows if r["kind"] == "mission" and r["inputs"]["where"].get("stop") == "search"
                and r["inputs"]["scenario"]["overrides"].get("n_uav", 1) == 1]  # a fleet's per-UAV TDO: no path
    assert len(missions) >= 4
    for o in missions:
        assert o["L"] <= min(o["L_start"], o["L_end"])
        assert 0 <= o["t_stop"] <= o["T_end"]
        assert o["stop_fraction"] == (o["t_stop"] / o["T_end"] if o["T_end"] else 0.0)
    assert summary["invariants"] == {"lb_violations": [], "tdo_above_ca_runs": [], "fleet_bound_violations": []}


def test_fleet_figure_from_the_store(tiny):
    """The fleet figure recomputed from the raw rows: per seed, best's certified bound with U
    UAVs is at most every method's answer with the first UAV alone, and each CSV row's
    objective_over_single is its objective over best's with one UAV on the same seed."""
    out, summary = tiny
    by_seed: dict = {}
    for r in _store_rows(out):
        scenario = r["inputs"]["scenario"]
        if r["kind"] == "solve" and not r["inputs"]["where"] and set(scenario["overrides"]) <= {"n_uav"}:
            U = scenario["overrides"].get("n_uav", 1)
            by_seed.setdefault(scenario["seed"], {}).setdefault(U, {})[r["method"]] = r["outputs"]
    checked = 0
    for by_size in by_seed.values():
        assert set(by_size) == {1, 2, 3, 4}
        for U, outs in by_size.items():
            for o in by_size[1].values():
                if o.get("objective") is not None:  # a bound-only method (relax) has none
                    assert outs["best"]["lower_bound"] <= o["objective"] * (1 + 1e-9), (U, o["method"])
                    checked += 1
    assert checked >= 2 * 4 * 5
    with open(out / "fig_fleet.csv") as fh:
        table = list(csv.DictReader(fh))
    ctx = Context(profile=PROFILES["tiny"])
    assert len(table) == len(by_seed) * 4 * 5
    for row in table:
        by_size = by_seed[ctx.spec(int(row["run"])).seed]
        single = by_size[1]["best"]["objective"]
        assert float(row["objective"]) == by_size[int(row["U"])][row["method"]]["objective"]
        assert abs(float(row["objective_over_single"]) - float(row["objective"]) / single) <= 1e-12 * float(row["objective"]) / single
    assert summary["fleet"]["available"] and summary["fleet"]["runs"] == len(by_seed)


def test_fleet_stop_figure_from_the_store(tiny):
    """The fleet placement figure recomputed from the raw mission rows: per seed and U, the
    certified placement's bound is at most the L of the k-means placement and of staying,
    and each CSV row's L_over_single is its L over the certified L with one UAV."""
    out, summary = tiny
    by_seed: dict = {}
    for r in _store_rows(out):
        scenario = r["inputs"]["scenario"]
        if r["kind"] == "mission" and scenario["preset"] == "small" and scenario["overrides"].get("K") == 8:
            U = scenario["overrides"].get("n_uav", 1)
            by_seed.setdefault(scenario["seed"], {}).setdefault(U, {})[r["inputs"]["where"]["stop"]] = r["outputs"]
    assert len(by_seed) == PROFILES["tiny"].fleet_stop_runs
    for by_size in by_seed.values():
        assert set(by_size) == {1, 2, 3, 4}
        for U, outs in by_size.items():
            assert set(outs) == {"global", "kmeans", "stay", "search"}
            for stop in ("global", "kmeans", "stay"):
                assert outs["global"]["lower_bound"] <= outs[stop]["L"] * (1 + 1e-9), (U, stop)
    with open(out / "fig_fleet_stop.csv") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == len(by_seed) * 4 * 4
    stops = {"global": "global", "kmeans": "kmeans", "stay": "stay", "tdo": "search"}
    for row in table:
        (by_size,) = by_seed.values()
        L = by_size[int(row["U"])][stops[row["mission"]]]["L"]
        assert float(row["L"]) == L
        assert abs(float(row["L_over_single"]) - L / by_size[1]["global"]["L"]) <= 1e-12
    assert summary["fleet_stop"]["available"] and summary["fleet_stop"]["bound_violations"] == []


def test_second_run_resumes_everything(tiny, tmp_path):
    out, _ = tiny
    again = rep.reproduce(tmp_path, profile="tiny", db=out / "results.sqlite", progress=False, only=["fig3", "fig8"])
    assert again["runs"]["done"] == 0 and again["runs"]["resumed"] == again["runs"]["total"]


def test_missing_method_is_reported_not_faked(tmp_path, monkeypatch):
    real = sweep.method_module

    def without_ca(kind, method):
        if kind == "solve" and method == "ca":
            raise sweep.Unavailable("heuristics.assignment.ca missing")
        return real(kind, method)

    monkeypatch.setattr(sweep, "method_module", without_ca)
    summary = rep.reproduce(tmp_path, profile="tiny", runs=1, only=["fig5", "fig6", "fig3"], progress=False)
    assert summary["figures"]["fig5"]["status"] == "not available: heuristics.assignment.ca missing"
    assert summary["figures"]["fig6"]["status"] == "not available: heuristics.assignment.ca missing"
    assert summary["figures"]["fig3"]["status"] == "ok"
    claims = {c["id"]: c for c in summary["claims"]}
    assert claims["ca"] == {**claims["ca"], "available": False, "reason": "not available: heuristics.assignment.ca missing"}
    assert "ours" not in claims["ca"]
    assert not (tmp_path / "fig5_channels.png").exists()
    assert "not available: heuristics.assignment.ca missing" in (tmp_path / "report.md").read_text()


def _count(db: Path) -> int:
    try:
        con = sqlite3.connect(db, timeout=1)
        try:
            return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        finally:
            con.close()
    except sqlite3.OperationalError:
        return 0


ONLY = "fig3,fig6,gap"


def test_sigkill_then_resume_gives_the_uninterrupted_rows(tiny, tmp_path):
    out, _ = tiny
    cmd = [sys.executable, "-m", "compare", "reproduce", "--tiny", "--only", ONLY, "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    db = tmp_path / "results.sqlite"
    deadline = time.time() + 120
    while _count(db) < 5 and proc.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    killed_at = _count(db)
    ctx = Context(profile=PROFILES["tiny"])
    expected = {r.key for name in ONLY.split(",") for r in rep.figure_module(name).runs(ctx).runs()}
    assert 5 <= killed_at < len(expected), "the kill must land part-way through the sweep"
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    resumed = {r["key"]: sweep.comparable(r["outputs"]) for r in _store_rows(tmp_path)}
    reference = {r["key"]: sweep.comparable(r["outputs"]) for r in _store_rows(out)}
    assert set(resumed) == expected
    assert resumed == {k: reference[k] for k in expected}


def test_cli_rejects_bad_arguments(tmp_path):
    from compare.cli import main

    assert main(["reproduce", "--out", str(tmp_path), "--jobs", "0"]) == 2
    assert main(["reproduce", "--out", str(tmp_path), "--backend", "spark"]) == 2
    assert main(["reproduce", "--out", str(tmp_path), "--only", "fig99"]) == 2
    assert main(["reproduce", "--out", str(tmp_path), "--scheduler", "tcp://x:1"]) == 2


def test_a_figure_script_runs_alone_on_the_same_store(tiny, tmp_path):
    out, _ = tiny
    for name in FIGURES:
        assert 'if __name__ == "__main__":' in (ROOT / "compare" / "figures" / f"{name}.py").read_text()
    done = run_process("-m", "compare.figures.fig4_assignment", "--tiny", "--db", out / "results.sqlite",
                       "--out", tmp_path, "--json", timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout)
    assert result["runs"] == {"total": 1, "resumed": 1, "done": 0, "failed": 0}
    assert (tmp_path / "fig4_assignment.png").exists() and (tmp_path / "fig4_assignment.csv").exists()
    assert not (tmp_path / "summary.json").exists()


@pytest.mark.slow
def test_quick_reproduction(tmp_path):
    started = time.time()
    done = run_process("-m", "compare", "reproduce", "--quick", "--jobs", "2", "--out", tmp_path, "--json", timeout=1800)
    assert done.returncode == 0, done.stderr[-2000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert all(f["status"] == "ok" for f in summary["figures"].values())
    assert all(c["available"] for c in summary["claims"])
    assert summary["invariants"] == {"lb_violations": [], "tdo_above_ca_runs": [], "fleet_bound_violations": []}
    print(f"quick reproduction: {time.time() - started:.0f} s")


def test_quick_and_full_run_every_tdo_and_aco_mission_by_the_exact_search(tmp_path, monkeypatch):
    """quick/full fly missions on longer slots (``mission_L``) and stop by the exact search."""
    from dataclasses import replace

    from compare import figures

    monkeypatch.setitem(figures.PROFILES, "tiny", replace(PROFILES["tiny"], mission_L=8.0))
    summary = rep.reproduce(tmp_path, profile="tiny", only=["fig8"], progress=False)
    assert summary["figures"]["fig8"]["status"] == "ok"
    assert summary["invariants"]["tdo_above_ca_runs"] == []
    missions = [r for r in _store_rows(tmp_path) if r["kind"] == "mission"]
    assert {r["inputs"]["where"]["stop"] for r in missions} == {"end", "search"}
    assert all(r["inputs"]["scenario"]["overrides"]["L"] == 8.0 for r in missions)


# --- --methods restricts the work, --option reaches the settings, --format, the CSVs ----------------


def test_methods_restrict_the_planned_and_stored_runs(tmp_path):
    """``--methods pso`` plans only the figures whose assignment methods are all chosen (and
    the gap figure with pso and its bound): the store holds exactly those runs."""
    from compare.figures import fig_gap

    modules = [rep.figure_module(n) for n in FIGURES]
    everything, _ = rep.plan_figures(Context(profile=PROFILES["tiny"]), modules)
    plans, skipped = rep.plan_figures(Context(profile=PROFILES["tiny"], methods=("pso",)), modules)
    assert set(plans) == {"fig4", "gap"} and set(skipped) == set(everything) - {"fig4", "gap"}
    assert all(s.status.startswith("skipped:") for s in skipped.values())
    planned = {r.key: r for p in plans.values() for r in p.runs()}
    assert {r.method for r in planned.values()} == {"pso", "relax"}
    assert len(planned) == 1 + PROFILES["tiny"].runs * 2
    assert len(planned) < sum(len(p.runs()) for p in everything.values()) / 20
    assert fig_gap.COMPARES_CHOSEN_METHODS
    summary = rep.reproduce(tmp_path, profile="tiny", methods=("pso",), progress=False)
    assert summary["runs"]["total"] == len(planned) and summary["runs"]["failed"] == 0
    stored = _store_rows(tmp_path)
    assert {r["key"] for r in stored} == set(planned)
    assert summary["figures"]["fig3"]["status"] == "skipped: also needs ga, not in --methods"
    assert summary["figures"]["fig7"]["status"].startswith("skipped: runs none of --methods")


def test_option_reaches_the_settings_of_the_figure_runs(tiny, tmp_path, capsys):
    """``--option pso.n_particles=3`` changes the stored settings (and so the key) of the
    figure's PSO run; a bad key, a bad value and an unused method exit 2 naming why."""
    from compare.figures.script import main

    out, _ = tiny
    db = str(tmp_path / "opt.sqlite")
    assert main("fig4", ["--tiny", "--db", db, "--out", str(tmp_path), "--option", "pso.n_particles=3",
                         "--option", "pso.termination.max_iterations=2", "--option", "pso.termination.patience=1"]) == 0
    (row,) = [r for r in Store(db).rows()]
    assert row["inputs"]["settings"]["n_particles"] == 3 and row["inputs"]["settings"]["termination"]["max_iterations"] == 2
    assert row["inputs"]["settings"]["termination"]["patience"] == 1
    assert row["inputs"]["settings"]["partial"] is True  # the figure's own setting stays
    assert row["outputs"]["iterations"] <= 2
    default = rep.figure_module("fig4").runs(Context(profile=PROFILES["tiny"])).runs()[0]
    assert row["key"] != default.key
    capsys.readouterr()
    assert main("fig4", ["--tiny", "--db", db, "--out", str(tmp_path), "--option", "pso.n_particle=3"]) == 2
    err = capsys.readouterr().err
    assert "n_particle" in err and "valid keys" in err and "n_particles" in err and len(err.strip().splitlines()) == 1
    assert main("fig4", ["--tiny", "--db", db, "--out", str(tmp_path), "--option", "pso.n_particles=many"]) == 2
    assert "n_particles: expected int" in capsys.readouterr().err
    assert main("fig4", ["--tiny", "--db", db, "--out", str(tmp_path), "--option", "ga.pop_size=4"]) == 2
    assert "no run of the chosen figures uses" in capsys.readouterr().err
    assert main("fig4", ["--tiny", "--db", db, "--out", str(tmp_path), "--option", "n_particles=4"]) == 2


def test_figure_format_svg_and_pdf_keep_the_csv(tiny, tmp_path):
    from compare.figures.script import main

    out, _ = tiny
    for fmt, magic in (("svg", b"<?xml"), ("pdf", b"%PDF")):
        dest = tmp_path / fmt
        assert main("fig4", ["--tiny", "--db", str(out / "results.sqlite"), "--out", str(dest), "--format", fmt]) == 0
        assert (dest / f"fig4_assignment.{fmt}").read_bytes()[:len(magic)] == magic
        assert (dest / "fig4_assignment.csv").exists() and not (dest / "fig4_assignment.png").exists()


def test_fig6_csv_is_relative_to_cas_cost_at_the_start(tiny):
    out, _ = tiny
    with open(out / "fig6_consumption.csv") as fh:
        rows = list(csv.DictReader(fh))
    start = {r["run"]: float(r["L"]) for r in rows if r["method"] == "ca" and r["slot_index"] == "0"}
    assert start
    for r in rows:
        if r["method"] == "tdo":
            assert float(r["L_rel"]) == pytest.approx(float(r["L"]) / float(r["L0_ca"]), rel=1e-12)
            assert float(r["L"]) <= float(r["L0_ca"]) * (1 + 1e-12)  # TDO never pays more than stopping at once
        elif r["S"]:
            assert float(r["L0_ca"]) == start[r["run"]]
            assert float(r["L_rel"]) == pytest.approx(float(r["L"]) / start[r["run"]], rel=1e-12)
            assert float(r["S_rel"]) == pytest.approx(float(r["S"]) / start[r["run"]], rel=1e-12)


def test_fig_gap_marks_solved_runs(tiny):
    from compare.figures.fig_gap import SOLVED

    out, _ = tiny
    with open(out / "fig_gap.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and all(r["solved"] == str(float(r["gap"]) < SOLVED) for r in rows)
    assert all(r["bound"] in ("best", "relax") for r in rows)


def test_figure_modules_do_not_import_the_command_line():
    """Layers: the figure scripts' parser is ``compare.figures.script``, below ``compare.cli``."""
    import ast

    for path in (ROOT / "compare" / "figures").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n.startswith(("compare.cli", "compare.commands")) for n in names), (path.name, names)


def test_no_issue_numbers_in_what_a_user_reads(tiny):
    import re

    out, _ = tiny
    texts = [(out / "report.md").read_text(), (ROOT / "docs" / "interface.md").read_text()]
    texts += [p.read_text() for p in (ROOT / "compare" / "figures").glob("*.py")]
    assert not any(re.search(r"\bissues? \d+", t) for t in texts)


def test_stream_figure_rows_hold_the_certificate(tiny):
    """fig_stream: every policy's J at least the hindsight optimum J*, J* at least its proven
    lower bound, both flight models and every horizon of the profile, and the report's sentence."""
    out, summary = tiny
    with open(out / "fig_stream.csv") as fh:
        rows = list(csv.DictReader(fh))
    profile = PROFILES["tiny"]
    assert {(r["flight_model"], int(r["epochs"])) for r in rows} == {
        (m, H) for m in ("paper", "rotary") for H in profile.stream_epochs}
    for r in rows:
        J, J_star, lb = float(r["J"]), float(r["J_star"]), float(r["lower_bound"])
        assert lb <= J_star <= J and float(r["regret"]) == pytest.approx(J / J_star - 1, abs=1e-15)
    stream = summary["stream"]
    assert stream["available"] and set(stream["by_flight_model"]) == {"paper", "rotary"}
    assert "moving pays" in (out / "report.md").read_text()


def test_fig5_says_in_how_many_runs_the_channel_budget_binds(tiny):
    """Fig. 5's points all sat at C = 2.5 unexplained: the figure counts the runs whose
    offloaded channels use the whole budget N_c, from its own CSV's decisions."""
    import csv

    out, summary = tiny
    table = summary["tables"]["fig5"]
    runs = {}
    with open(out / "fig5_channels.csv") as f:
        for row in csv.DictReader(f):
            used, most = runs.get(row["run"], (0.0, 0))
            runs[row["run"]] = (used + float(row["channels"]), most + (row["site"] != "MD"))
    n_c = rep.figure_module("fig5").runs(Context(profile=PROFILES["tiny"])).items[0][1].scenario.build().params.N_c
    assert table["runs_budget_binds"] == sum(used >= n_c * (1 - 1e-6) for used, _ in runs.values())
    assert table["most_offloaded"] == max(most for _, most in runs.values())
