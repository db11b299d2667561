"""A method registered at run time (``registry.register`` in a script, not an entry point)
in parallel sweeps: its spec travels to the workers, a method a worker cannot import is
refused before the first run, and a sweep with failures names the first failure's reason."""

from __future__ import annotations

import csv
import sys
import textwrap
from pathlib import Path

import pytest

from compare import sweep
from compare.figures import script
from compare.store import Store
from formulations import registry
from formulations.core.errors import InputError, SolverError
from tests.support import run_process

ROOT = Path(__file__).resolve().parents[1]
TOY = (ROOT / "tests" / "toy_method.py").read_text()
#: What a user's script does: register a method from a module next to it, then run the CLI.
DRIVER = textwrap.dedent("""
    import sys
    from formulations import registry
    from compare.cli import main
    registry.register(registry.MethodSpec(name="biggest", kind="assignment", module={module!r}, settings="ToySettings"))
    {extra}
    if __name__ == "__main__":
        sys.exit(main(sys.argv[1:]))
""")


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    """A module file ``figs_toy_plugin.py`` in a folder on sys.path (as a script's folder is)."""
    (tmp_path / "figs_toy_plugin.py").write_text(TOY)
    (tmp_path / "figs_failing_plugin.py").write_text(TOY.replace('    clock = Stopwatch()', '    raise ValueError("this toy always fails")'))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for name in ("biggest", "failing"):
        registry.unregister("assignment", name)
    sys.modules.pop("figs_toy_plugin", None)
    sys.modules.pop("figs_failing_plugin", None)


def _spec(name, module):
    return registry.MethodSpec(name=name, kind="assignment", module=module, settings="ToySettings")


def test_a_worker_without_the_registration_runs_it_from_the_shipped_spec(plugin_dir):
    """``execute_with`` is what a fresh worker does: its registry lacks the method until the
    caller's spec registers it."""
    spec = registry.register(_spec("biggest", "figs_toy_plugin"))
    run = sweep.make_run("solve", "biggest", sweep.scenario_spec("small", 3), root=7)
    shipped = sweep.used_specs([run])
    assert spec in shipped
    registry.unregister("assignment", "biggest")  # a worker process: only built-ins and entry points
    assert "unknown assignment method 'biggest'" in sweep.execute(run).error
    outcome = sweep.execute_with(shipped, run)
    assert outcome.error is None and outcome.outputs["status"] == "feasible"


def test_a_method_defined_in_main_is_refused_before_the_first_run(plugin_dir, tmp_path):
    spec = registry.register(_spec("biggest", "__main__"))
    with pytest.raises(InputError, match="'biggest' is defined in the script you ran .*--jobs 1"):
        sweep.check_importable([spec])
    missing = _spec("failing", "figs_no_such_module")
    with pytest.raises(InputError, match="'failing' .* not on sys.path"):
        sweep.check_importable([missing])
    sweep.check_importable(sweep.used_specs([sweep.make_run("solve", "pso", sweep.scenario_spec("small", 3), root=7)]))


def test_a_failed_sweep_names_the_first_reason_and_that_a_rerun_cannot_fix_it(plugin_dir, tmp_path):
    registry.register(_spec("failing", "figs_failing_plugin"))
    runs = [sweep.make_run("solve", "failing", sweep.scenario_spec("small", s), root=7) for s in (1, 2)]
    with Store(tmp_path / "s.sqlite") as store:
        stats = sweep.run_sweep(runs, store, progress=False)
        assert (stats.failed, stats.done) == (2, 0)
        assert store.failures()  # still recorded for the next sweep
    sentence = stats.first_failure.sentence()
    assert "'failing'" in sentence and "this toy always fails" in sentence and "fails the same way" in sentence
    assert not stats.first_failure.retryable


@pytest.mark.slow
def test_a_failed_reproduction_says_why_in_its_error(plugin_dir, tmp_path):
    registry.register(_spec("failing", "figs_failing_plugin"))
    args = _args(tmp_path / "out", methods="failing")
    with pytest.raises(SolverError, match="runs failed; first failure: solve 'failing': ValueError: this toy always fails"):
        script.reproduce_from(args, only=["gap"], write_report=False)


def _args(out, **kw):
    import argparse

    p = argparse.ArgumentParser()
    script.add_arguments(p)
    argv = ["--tiny", "--runs", "1", "--out", str(out)]
    for k, v in kw.items():
        argv += [f"--{k.replace('_', '-')}", v]
    return p.parse_args(argv)


def _driver(tmp_path, module, extra=""):
    (tmp_path / "figs_toy_plugin.py").write_text(TOY)
    path = tmp_path / "driver.py"
    path.write_text(DRIVER.format(module=module, extra=extra))
    return path


def _reproduce(tmp_path, driver, *options):
    return run_process(driver, "reproduce", "--tiny", "--jobs", "2", "--only", "gap", "--runs", "1", "--methods", "ran",
                       "--extra-method", "biggest", "--out", tmp_path / "out", *options, cwd=tmp_path, timeout=600)


@pytest.mark.slow
def test_a_script_defined_method_is_refused_with_one_line(tmp_path):
    driver = _driver(tmp_path, "__main__", extra="from figs_toy_plugin import solve, ToySettings")
    done = _reproduce(tmp_path, driver)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "'biggest'" in lines[0] and "--jobs 1" in lines[0]
    with Store(tmp_path / "out" / "results.sqlite") as store:
        assert store.count() == 0  # refused before the first run


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["local", "dask"])
def test_a_script_registered_method_runs_in_a_parallel_reproduction(tmp_path, backend):
    """``reproduce --jobs 2 --only gap`` from a user's script (joblib/loky and Dask workers)."""
    driver = _driver(tmp_path, "figs_toy_plugin")
    done = _reproduce(tmp_path, driver, "--backend", backend)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(tmp_path / "out" / "fig_gap.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["method"] for r in rows} == {"ran", "biggest"}
    mine = next(r for r in rows if r["method"] == "biggest")
    assert float(mine["objective"]) >= float(mine["lower_bound"])  # the certified bound holds for it too
