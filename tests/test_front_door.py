"""The front door (docs/interface.md "Install" and "Python API"): nothing written into the
package at run time, one version, a foreign package named in one line, ``import uavfog``
giving the CLI's answers, and imports that go one way."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import uavfog
from compare.cli import main
from tests.support import dist_info

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("uavfog", "compare", "heuristics", "formulations")


def python(code: str, *, cwd: Path, env: dict | None = None, path: list[Path] | None = None, args=("-c",)):
    """Run ``python -c code`` (or ``python -m ...``) in a fresh process."""
    env = {**os.environ, **(env or {})}
    env["PYTHONPATH"] = os.pathsep.join(str(p) for p in (path or [ROOT]))
    return subprocess.run([sys.executable, *args, code], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def numba_files() -> dict[Path, float]:
    return {p: p.stat().st_mtime for pkg in PACKAGES for ext in ("*.nbi", "*.nbc") for p in (ROOT / pkg).rglob(ext)}


# ---------------------------------------------------------------------------------------
# numba's cache
# ---------------------------------------------------------------------------------------


def test_numba_cache_is_written_to_the_user_cache_never_into_the_package(tmp_path):
    before = numba_files()
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    code = ("from formulations.core import scenario as sc\n"
            "from heuristics.assignment import ca\n"
            "ca.solve(sc.generate(sc.preset_params('small'), 1, preset='small'), rng=1)\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={**env, "UAVFOG_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    assert numba_files() == before  # nothing new or rewritten under the package folders
    written = [p.name for p in (tmp_path / "cache" / "numba").rglob("*") if p.suffix in (".nbi", ".nbc")]
    assert any(n.startswith("ca.") and n.endswith(".nbi") for n in written), written


@pytest.mark.parametrize("numba_first", [False, True])
def test_numba_cache_dir_points_at_the_user_cache_even_if_numba_came_first(tmp_path, numba_first):
    code = ("import numba\n" if numba_first else "") + "import formulations, numba\nprint(numba.config.CACHE_DIR)"
    env = {"UAVFOG_CACHE_DIR": str(tmp_path / "c"), "NUMBA_CACHE_DIR": ""}
    proc = python(code, cwd=tmp_path, env=env)
    assert proc.stdout.strip() == str(tmp_path / "c" / "numba"), proc.stderr


def test_a_users_numba_cache_dir_is_honoured(tmp_path):
    proc = python("import formulations, numba; print(numba.config.CACHE_DIR)", cwd=tmp_path,
                  env={"UAVFOG_CACHE_DIR": str(tmp_path / "c"), "NUMBA_CACHE_DIR": str(tmp_path / "mine")})
    assert proc.stdout.strip() == str(tmp_path / "mine"), proc.stderr


# ---------------------------------------------------------------------------------------
# version
# ---------------------------------------------------------------------------------------


def test_version_is_pyprojects_in_python_and_on_the_command_line(tmp_path):
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert uavfog.__version__ == version
    for module in ("uavfog", "compare"):
        proc = python("--version", cwd=tmp_path, args=("-m", module))
        assert proc.returncode == 0 and proc.stdout.strip() == f"uavfog {version}", (module, proc.stderr)


def test_console_script_is_the_front_door():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"uavfog": "uavfog.cli:main"}


# ---------------------------------------------------------------------------------------
# a foreign package shadowing one of ours
# ---------------------------------------------------------------------------------------


def fake_distribution(site: Path, package: str, dist: str = "foo") -> None:
    """``site/package/__init__.py`` owned (RECORD) by distribution ``dist`` 1.0."""
    (site / package).mkdir(parents=True)
    (site / package / "__init__.py").write_text("VALUE = 'not uavfog'\n")
    dist_info(site, dist, "1.0", record=[f"{package}/__init__.py"])


@pytest.mark.parametrize("package", ["formulations", "compare"])
def test_a_foreign_distribution_is_named_in_one_line(tmp_path, package):
    site, cwd = tmp_path / "site", tmp_path / "cwd"
    cwd.mkdir()
    fake_distribution(site, package)
    for args in (("-c", "import uavfog"), ("-m", "uavfog", "--help")):
        proc = subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=120,
                              env={**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])})
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 1 and len(lines) == 1, proc.stderr
        assert lines[0].startswith("uavfog: error: package ") and package in lines[0]
        assert "'foo'" in lines[0] and "pip uninstall foo" in lines[0] and "reinstall" in lines[0]
        assert proc.stdout == ""


#: What an editable install adds: a finder after the path finder, so a folder on sys.path wins.
EDITABLE = """
import importlib.machinery, sys
class Editable:
    @classmethod
    def find_spec(cls, name, path=None, target=None):
        if name in ("uavfog", "compare", "heuristics", "formulations"):
            return importlib.machinery.PathFinder.find_spec(name, [{root!r}])
sys.meta_path.insert(sys.meta_path.index(importlib.machinery.PathFinder) + 1, Editable)
import uavfog
"""


def test_a_folder_left_without_init_is_named(tmp_path):
    site, cwd = tmp_path / "site", tmp_path / "cwd"
    cwd.mkdir()
    (site / "heuristics" / "paths" / "__pycache__").mkdir(parents=True)  # what an old wheel's numba cache left
    proc = python(EDITABLE.format(root=str(ROOT)), cwd=cwd, path=[site])
    assert proc.returncode == 1
    line, = proc.stderr.strip().splitlines()
    assert str(site / "heuristics") in line and "without __init__.py" in line and "delete" in line


def test_a_sound_install_has_no_problem():
    from uavfog._install import install_problem

    assert install_problem() is None


# ---------------------------------------------------------------------------------------
# import uavfog: the CLI's answers
# ---------------------------------------------------------------------------------------


def cli_json(capsys, *argv) -> dict:
    assert main([str(a) for a in argv] + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def without_time(obj: dict) -> dict:
    return {k: v for k, v in obj.items() if not k.endswith("time_s")}


def test_uavfog_functions_give_the_commands_answers(tmp_path, capsys):
    path = tmp_path / "s.json"
    cli_json(capsys, "scenario", "--preset", "small", "--seed", "4", "--out", path)
    scen = uavfog.scenario("small", seed=4, out=tmp_path / "same.json")
    assert (tmp_path / "same.json").read_bytes() == path.read_bytes()

    res = uavfog.solve(scen, "pso", options={"n_particles": 8, "termination.patience": 9, "termination.max_iterations": 4}, seed=2)
    assert type(res).__name__ == "SolveResult" and res.iterations == 4
    got = cli_json(capsys, "solve", path, "--method", "pso", "--option", "n_particles=8",
                   "--option", "termination.patience=9", "--option", "termination.max_iterations=4", "--seed", "2")
    assert without_time(got) == without_time(json.loads(json.dumps(res.to_json())))
    assert uavfog.evaluate(path, res).objective == res.objective  # the model re-evaluates the decision

    planned = uavfog.plan(path, "exact")
    assert type(planned).__name__ == "PathResult"
    assert planned.R == cli_json(capsys, "plan", path, "--planner", "exact")["R"]

    flown = uavfog.mission(scen, "ca", seed=3)
    assert type(flown).__name__ == "MissionResult"
    assert flown.L == cli_json(capsys, "mission", path, "--method", "ca", "--seed", "3")["L"]


def test_uavfog_methods_lists_the_registry():
    from formulations import registry

    assert [s.name for s in uavfog.methods("planner")] == list(registry.names("planner"))
    assert len(uavfog.methods()) == len(registry.names("assignment")) + len(registry.names("planner"))


# ---------------------------------------------------------------------------------------
# layers
# ---------------------------------------------------------------------------------------


def imports_of(path: Path) -> set[str]:
    text = path.read_text(encoding="utf-8")
    return set(re.findall(r"^\s*(?:from|import)\s+([a-zA-Z_][\w.]*)", text, flags=re.M))


@pytest.mark.parametrize("package", ["compare", "heuristics", "formulations"])
def test_no_lower_layer_imports_uavfog(package):
    offenders = [str(p.relative_to(ROOT)) for p in (ROOT / package).rglob("*.py")
                 if any(m == "uavfog" or m.startswith("uavfog.") for m in imports_of(p))]
    assert offenders == []


def test_commands_never_import_the_cli():
    offenders = [p.name for p in (ROOT / "compare" / "commands").glob("*.py") if "compare.cli" in imports_of(p)]
    assert offenders == []


# ---------------------------------------------------------------------------------------
# uavfog cache
# ---------------------------------------------------------------------------------------


def test_cache_lists_its_parts_and_clear_empties_them(tmp_path, monkeypatch):
    from formulations.core import cache
    monkeypatch.setenv("UAVFOG_CACHE_DIR", str(tmp_path / "c"))
    assert cache.cache_contents() == {"folder": str(tmp_path / "c"), "parts": {}}
    cache.put("euclid", "k1", {"a": np.arange(3)})
    cache.put("euclid", "k2", {"a": np.arange(4)})
    (cache.user_cache_dir("numba", "sub") / "x.nbi").write_bytes(b"12345")
    parts = cache.cache_contents()["parts"]
    assert parts["euclid"]["files"] == 2 and parts["euclid"]["bytes"] == sum(
        p.stat().st_size for p in (tmp_path / "c" / "euclid").iterdir() if p.name != cache.MARKER)
    assert parts["numba"] == {"files": 1, "bytes": 5}
    assert cache.clear_cache() == 3
    assert cache.cache_contents()["parts"] == {"euclid": {"files": 0, "bytes": 0}, "numba": {"files": 0, "bytes": 0}}
    assert cache.get("euclid", "k1", ("a",)) is None


COUNT_COMPILES = """
import sys, numba.core.event as ev
compiled = []
class Count(ev.Listener):
    def on_start(self, event):
        compiled.append(event.data['dispatcher'].py_func.__qualname__)
    def on_end(self, event):
        pass
ev.register("numba:compile", Count())
from compare.cli import main
for argv in COMMANDS:
    try:
        main(argv)
    except SystemExit as exc:
        assert not exc.code, (argv, exc.code)
print(sorted(set(compiled)))
"""


@pytest.mark.slow
def test_cache_warm_compiles_every_kernel_the_commands_use(tmp_path):
    """After ``uavfog cache --warm`` in an empty cache, plans with every compiled planner,
    solves with every heuristic and missions with every stop kind and link model compile
    nothing."""
    from formulations.core.scenario import generate, preset_params, save
    from formulations.data import movingai_map
    env = {**{k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}, "UAVFOG_CACHE_DIR": str(tmp_path / "c")}
    warm = subprocess.run([sys.executable, "-m", "compare", "cache", "--warm", "--json"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=900, env=env)
    assert warm.returncode == 0, warm.stderr
    assert json.loads(warm.stdout)["parts"]["numba"]["files"] > 0
    commands = []
    for link_model in ("distance", "blocked", "nlos"):
        path = tmp_path / f"{link_model}.json"
        save(generate(preset_params("paper", {"link_model": link_model}), 3, preset="paper"), path)
        commands += [["mission", str(path), "--method", m, "--seed", "1", "-q"] for m in ("tdo", "ours", "global")]
        commands += [["solve", str(path), "--method", m, "--seed", "1", "-q"] for m in ("ran", "ga", "pso", "ca", "best")]
    boston = str(movingai_map("Boston_0_256"))
    commands += [["plan", boston, "--planner", p, "--from", "5,14", "--to", "254,254", "-q", *extra]
                 for p, extra in (("euclid", []), ("exact", []), ("exact", ["--octile"]))]
    proc = subprocess.run([sys.executable, "-c", f"COMMANDS = {commands!r}\n" + COUNT_COMPILES], cwd=tmp_path,
                          capture_output=True, text=True, timeout=900, env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]", proc.stdout[-2000:]
