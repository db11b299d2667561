"""The exit codes of docs/interface.md that no other test reaches, each in a real process:
1 (an internal error, one line), 130 (Ctrl-C), 1 from ``reproduce`` when runs fail, and
the installed ``uavfog`` console script itself."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from tests.support import run_process

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}



def test_an_internal_error_exits_1_with_one_line(tmp_path):
    """A bug inside uavfog (here: scenario loading raising ZeroDivisionError) is exit 1 and
    one stderr line naming the exception, nothing on stdout, no traceback."""
    proc = run_process("-c", textwrap.dedent("""
        from compare.cli import main
        from formulations.core import scenario

        def broken(path, **kwargs):
            raise ZeroDivisionError("boom")

        scenario.load = broken
        raise SystemExit(main(["solve", "s.json", "--method", "ran", "--json"]))
    """), cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert proc.stdout == ""
    assert proc.stderr == "uavfog: internal error: ZeroDivisionError: boom\n"


def test_reproduce_exits_1_when_runs_fail(tmp_path):
    """Every run of the sweep failing (an internal path patched to raise): `reproduce`
    still writes its summary, counts the failures there and exits 1 with one line."""
    proc = run_process("-c", textwrap.dedent("""
        from compare import sweep
        from compare.cli import main

        def broken(run):
            raise RuntimeError("run broke")

        sweep._execute = broken
        raise SystemExit(main(["reproduce", "--tiny", "--only", "gap", "--jobs", "1", "--out", "out"]))
    """), cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith("uavfog: error: ") and "failed" in lines[-1], proc.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["runs"]["failed"] == summary["runs"]["total"] > 0 and summary["runs"]["done"] == 0


def _ctrl_c_as_at_a_terminal():
    """SIGINT's default action in the child, as a terminal's foreground job has it: a suite
    started in the background of a non-interactive shell (``pytest ... &``) hands its
    children SIGINT ignored, and Python then installs no KeyboardInterrupt for it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_exits_130(tmp_path):
    """SIGINT to a running `reproduce` (its results store exists, so it is sweeping): exit
    130 and one line, `uavfog: interrupted`."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "compare", "reproduce", "--tiny", "--jobs", "1", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=tmp_path,
                            preexec_fn=_ctrl_c_as_at_a_terminal)
    try:
        deadline = time.monotonic() + 240
        while not (out / "results.sqlite").exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "reproduce ended before it could be interrupted"
        time.sleep(0.5)  # inside the sweep
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "uavfog: interrupted", err


def test_the_uavfog_console_script_runs_this_checkout(tmp_path):
    """The installed console script (``[project.scripts] uavfog``, which runs ``compare.cli``), run
    from a folder outside the clone: `--help` exits 0, and `scenario` + `solve` give the
    answer the library gives. A ``sitecustomize`` records which ``compare.cli`` it ran, so
    the test knows it exercised this checkout. Without the script on PATH (uavfog not
    installed in this environment) the same commands run as ``python -m compare``, the
    module the script calls, and the test says so in its output."""
    import importlib
    import tomllib

    from compare.testing import make_scenario
    from formulations.core import scenario as sc
    from heuristics.assignment import ca

    module, function = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]["uavfog"].split(":")
    assert callable(getattr(importlib.import_module(module), function))
    trace = tmp_path / "trace"
    hooks = tmp_path / "hooks"
    hooks.mkdir()
    (hooks / "sitecustomize.py").write_text(textwrap.dedent(f"""
        import atexit, sys

        def _record():
            cli = sys.modules.get("compare.cli")
            with open({str(trace)!r}, "a") as fh:
                fh.write((cli.__file__ if cli else "no compare.cli") + "\\n")

        atexit.register(_record)
    """))
    script = shutil.which("uavfog")
    command = [script] if script else [sys.executable, "-m", "compare"]
    if not script:
        print("uavfog is not on PATH: running python -m compare instead")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(hooks), str(ROOT)])}

    def uavfog(*args):
        return subprocess.run([*command, *args], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)

    helped = uavfog("--help")
    assert helped.returncode == 0 and "usage: uavfog" in helped.stdout, helped.stderr
    assert uavfog("scenario", "--preset", "small", "--seed", "4", "--out", "s.json").returncode == 0
    solved = uavfog("solve", "s.json", "--method", "ca", "--seed", "2", "--json")
    assert solved.returncode == 0, solved.stderr
    scen = make_scenario("small", 4)
    assert sc.dumps(sc.load(tmp_path / "s.json")) == sc.dumps(scen)
    out = json.loads(solved.stdout)
    expected = ca.solve(scen, rng=2).to_json()
    assert {k: v for k, v in out.items() if k != "solve_time_s"} == {k: v for k, v in expected.items() if k != "solve_time_s"}
    ran = trace.read_text().split()
    assert len(ran) == 3 and all(Path(f).resolve() == ROOT / "compare" / "cli.py" for f in ran), ran
