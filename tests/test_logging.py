"""``-v``, ``-vv``, ``-q`` on every subcommand, one ``uavfog`` logger configured by the CLI
only, and progress off a terminal only when asked (docs/interface.md "Logging")."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from compare.cli import main
from tests.support import run_process

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ("formulations", "heuristics", "compare", "uavfog")



@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A small scenario and a solve result of it."""
    import uavfog
    from formulations.core import scenario as sc
    from formulations.core.result import json_value

    d = tmp_path_factory.mktemp("log")
    scen = uavfog.scenario("small", 2)
    sc.save(scen, d / "s.json")
    (d / "r.json").write_text(json.dumps(json_value(uavfog.solve(scen, "ca", seed=1).to_json())))
    return d


def commands(d: Path) -> dict[str, list]:
    return {
        "scenario": ["scenario", "--preset", "small", "--seed", "2", "--out", d / "again.json"],
        "solve": ["solve", d / "s.json", "--method", "ca", "--seed", "1"],
        "evaluate": ["evaluate", d / "s.json", d / "r.json"],
        "plan": ["plan", d / "s.json", "--planner", "exact"],
        "mission": ["mission", d / "s.json", "--method", "ca", "--seed", "1"],
        "methods": ["methods", "--kind", "planner"],
    }


def in_process(capsys, argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("command", ["scenario", "solve", "evaluate", "plan", "mission"])
def test_info_lines_only_with_v_and_nothing_with_q(capsys, files, command):
    argv = commands(files)[command]
    code, out, err = in_process(capsys, argv)
    assert code == 0 and "uavfog: info" not in err, err
    code, out_v, err_v = in_process(capsys, ["-v", *argv])
    assert code == 0 and re.search(rf"^uavfog: info: {command}", err_v, re.M), err_v
    assert "uavfog: debug" not in err_v
    code, out_q, err_q = in_process(capsys, [*argv, "-q"])
    assert code == 0 and err_q == "" and out_q.strip()


def test_methods_quiet_prints_only_its_result(capsys, files):
    code, out, err = in_process(capsys, ["methods", "-q"])
    assert code == 0 and err == "" and "pso" in out


def test_an_error_still_shows_under_q(capsys, files):
    code, out, err = in_process(capsys, ["-q", "solve", str(files / "s.json"), "--method", "nope"])
    assert code == 2 and err.startswith("uavfog: error: ") and out == ""


def test_v_in_a_real_process(files):
    proc = run_process("-m", "uavfog", "solve", files / "s.json", "--method", "ca", "--seed", "1", "-v", "--json", cwd=files)
    assert proc.returncode == 0, proc.stderr
    assert "uavfog: info: solve: ca" in proc.stderr
    json.loads(proc.stdout)  # stdout is the one JSON object


def test_vv_shows_debug_lines_and_the_solvers_own_log_but_stdout_stays_one_object(files):
    proc = run_process("-m", "uavfog", "-vv", "solve", files / "s.json", "--method", "exact", "--json", cwd=files)
    assert proc.returncode == 0, proc.stderr
    assert len(proc.stdout.splitlines()) == 1 and json.loads(proc.stdout)["method"] == "exact"
    assert re.search(r"^uavfog: debug: formulations\.assignment\.(relax|exact): ", proc.stderr, re.M), proc.stderr[:2000]
    assert "Clarabel" in proc.stderr or "CLARABEL" in proc.stderr  # cvxpy's and Clarabel's logs
    assert "HiGHS" in proc.stderr  # the MILP's log


def test_quiet_process_writes_nothing_on_stderr(files):
    proc = run_process("-m", "uavfog", "mission", files / "s.json", "--method", "ca", "--seed", "1", "--json", "-q", "--progress", cwd=files)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


def test_progress_flag_shows_progress_off_a_terminal(capsys, files):
    argv = ["solve", files / "s.json", "--method", "ca", "--seed", "1", "--json"]
    code, _, plain = in_process(capsys, argv)
    code_asked, _, asked = in_process(capsys, [*argv, "--progress"])
    assert code == code_asked == 0
    assert plain == "" and "solve ca" in asked and "iteration" in asked


def test_library_code_configures_no_logging(tmp_path):
    """Importing and running the library adds no handler and sets no level anywhere."""
    code = ("import logging, uavfog\n"
            "import compare.cli, compare.sweep, compare.figures.reproduce\n"
            "s = uavfog.scenario('small', seed=1)\n"
            "uavfog.solve(s, 'relax')\n"
            "loggers = [logging.getLogger(n) for n in logging.root.manager.loggerDict if n.startswith('uavfog')]\n"
            "print(len(logging.root.handlers), sum(len(l.handlers) for l in loggers), "
            "sorted({l.level for l in loggers}))\n")
    proc = run_process("-c", code, cwd=tmp_path, ok=True)
    assert proc.stdout.split() == ["0", "0", "[0]"]


def test_no_library_module_touches_handlers_or_levels():
    offenders = []
    for package in LIBRARY:
        for path in (ROOT / package).rglob("*.py"):
            if path == ROOT / "compare" / "cli.py":
                continue
            text = path.read_text(encoding="utf-8")
            if re.search(r"basicConfig|addHandler|\.setLevel\(|dictConfig|fileConfig", text):
                offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []
