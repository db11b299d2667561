"""``--json`` never fails on non-finite numbers, and progress never garbles stderr."""

import io
import json

import pytest

from compare.cli import main
from compare import progress
from compare.progress import Progress


def strict_json(text: str):
    """Parse like a strict JSON reader: NaN and Infinity are not JSON."""
    def reject(name):
        raise AssertionError(f"non-JSON constant {name} in output")
    return json.loads(text, parse_constant=reject)


@pytest.fixture(scope="module")
def noisy_scenario(tmp_path_factory):
    """A batch where offloading is hopeless (noise at 0 dBm/Hz, the top of its accepted
    range: ``N0_dBm_Hz=0``). Since the rate uses log1p, solves stay finite; an
    all-DC decision for out-of-range MDs still costs inf (the evaluate test below)."""
    path = tmp_path_factory.mktemp("noisy") / "s.json"
    assert main(["scenario", "--preset", "small", "--seed", "1", "--set", "N0_dBm_Hz=0", "--out", str(path)]) == 0
    return path


def test_solve_json_maps_non_finite_numbers_to_null(tmp_path, capsys, monkeypatch):
    """A result that carries inf and -inf (a first iteration with no feasible candidate, a
    bound of -inf) prints them as null through ``solve --json``; the built-in methods' own
    numbers stay finite on every accepted scenario, so a plug-in reports them here."""
    from dataclasses import replace

    from formulations import registry
    from tests import toy_method

    real = toy_method.solve
    monkeypatch.setattr(toy_method, "solve", lambda *a, **k: replace(
        real(*a, **k), lower_bound=float("-inf"), history=(float("inf"), real(*a, **k).objective)))
    spec = registry.MethodSpec(name="toy_unbounded", kind="assignment", module="tests.toy_method",
                               settings="ToySettings", capabilities={"lower_bound"})
    registry.register(spec)
    try:
        path = tmp_path / "s.json"
        assert main(["scenario", "--preset", "small", "--seed", "1", "--out", str(path)]) == 0
        capsys.readouterr()
        code = main(["solve", str(path), "--method", spec.name, "--json"])
        out, err = capsys.readouterr()
    finally:
        registry.unregister("assignment", spec.name)
    assert code == 0, err
    result = strict_json(out)
    assert result["lower_bound"] is None and result["history"][0] is None
    assert isinstance(result["history"][1], float) and isinstance(result["objective"], float)


def test_json_value_maps_every_non_finite_number_to_null():
    from formulations.core.result import json_value

    assert json_value({"a": [1.0, float("inf"), float("-inf"), float("nan")], "b": (2, None)}) == {
        "a": [1.0, None, None, None], "b": [2, None]}


def test_evaluate_json_maps_an_infinite_cost_to_null(noisy_scenario, tmp_path, capsys):
    capsys.readouterr()
    assert main(["solve", str(noisy_scenario), "--method", "ran", "--seed", "1", "--json"]) == 0
    decision = strict_json(capsys.readouterr().out)["decision"]
    decision["site"] = ["DC"] * len(decision["site"])
    path = tmp_path / "d.json"
    path.write_text(json.dumps(decision))
    assert main(["evaluate", str(noisy_scenario), str(path), "--json"]) == 0
    result = strict_json(capsys.readouterr().out)
    assert result["objective"] is None and result["feasible"] is False


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_off_a_terminal_writes_nothing_unless_asked(capsys, monkeypatch):
    def work():
        with Progress("work", total=3, unit="step") as bar:
            for k in range(1, 4):
                bar.update(k, f"at {k}")
        return capsys.readouterr().err

    assert work() == ""
    monkeypatch.setattr(progress, "_mode", "on")  # the CLI's --progress
    err = work()
    assert err.count("\n") == 1 and err.endswith("\n") and "3/3" in err and "at 3" in err
    monkeypatch.setattr(progress, "_mode", "off")  # the CLI's -q
    assert work() == ""


def test_progress_writes_nothing_when_the_work_fails_off_a_terminal(capsys):
    with pytest.raises(RuntimeError):
        with Progress("work", total=3) as bar:
            bar.update(1)
            raise RuntimeError("boom")
    assert capsys.readouterr().err == ""


def test_progress_line_is_ended_before_an_error_on_a_terminal(monkeypatch):
    terminal = _Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    with pytest.raises(RuntimeError):
        with Progress("work", total=100) as bar:
            bar.update(5, "busy")
            raise RuntimeError("boom")
    shown = terminal.getvalue()
    assert "work" in shown and shown.endswith(("\r", "\n")), repr(shown)
