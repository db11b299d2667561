"""Helpers shared by the test modules (one place; test modules never import each other).

The scenario factory is ``compare.testing.make_scenario`` (the one users get); here live
the shipped Moving AI maps, random ``paper`` grids and the path checks of the planner
tests, random UAV positions, the cheap heuristic settings of the mission tests, the
command line run in this process (``run_cli``) and the repository's scripts as modules
(``load_script``).
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import sys
from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from formulations.core.grid import Grid
from formulations.core.model import trajectory_value
from formulations.core.termination import Termination
from formulations.data import movingai_dir
from heuristics.assignment import ca, pso

#: The Moving AI maps shipped in the package.
MOVINGAI = movingai_dir()
#: The repository's scripts (``scripts/``).
SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"

#: CA stopped after 8 iterations: the stop and global searches solve many positions, and
#: their tests compare two searches run with the same settings, not CA's quality.
FAST_CA = ca.CaSettings(termination=Termination(max_iterations=8, patience=5))
#: 12 iterations: runs long enough for the replay tests to have steps worth replaying.
REPLAY_CA = ca.CaSettings(termination=Termination(max_iterations=12, patience=5))
REPLAY_PSO = pso.PsoSettings(termination=Termination(max_iterations=12, patience=5))


def paper_grid(rng: np.random.Generator, size: int = 100) -> Grid:
    """A ``paper`` obstacle grid (docs/model.md section 1): 20-30 % distinct random blocked cells."""
    n = size * size
    blocked = np.zeros(n, dtype=bool)
    blocked[rng.choice(n, rng.integers(n // 5, 3 * n // 10 + 1), replace=False)] = True
    return Grid(blocked.reshape(size, size), 1.0)


def connected_pair(rng: np.random.Generator, grid: Grid, lo: float = 20, hi: float = 60):
    """Random free start and goal cells, ``lo..hi`` cells apart, in one component."""
    from formulations.paths.graph import components

    labels = components(grid)
    free = np.argwhere(~grid.blocked)
    while True:
        s, g = free[rng.integers(len(free), size=2)]
        if lo <= np.hypot(*(s - g)) <= hi and labels[tuple(s)] == labels[tuple(g)]:
            return tuple(int(v) for v in s), tuple(int(v) for v in g)


def assert_flyable(grid: Grid, points, start, goal):
    """No segment touches a blocked cell (closed test = no corner cutting); ends at the centres."""
    p = np.asarray(points, dtype=float)
    assert np.allclose(p[0], grid.centre(np.array(start))) and np.allclose(p[-1], grid.centre(np.array(goal)))
    if len(p) > 1:
        assert not np.any(grid.segments_hit(p[:-1], p[1:], closed=True))


def assert_grid_path(grid: Grid, points, start, goal):
    """A flyable path of cell centres stepping between 8-neighbours."""
    assert_flyable(grid, points, start, goal)
    cells = np.asarray(points) / grid.cell - 0.5
    assert np.allclose(cells, np.round(cells))
    steps = np.abs(np.diff(np.round(cells), axis=0))
    assert np.all(steps.max(axis=1) == 1)


def assert_scored(result, grid: Grid, phi: float = 2.0):
    """R, length and turns are the model's trajectory value of the returned path."""
    value = trajectory_value(result.path, phi=phi, unit=grid.cell)
    assert result.R == pytest.approx(value.R, abs=1e-9)
    assert result.length == pytest.approx(value.length, abs=1e-9)
    assert result.turns == value.turns


def random_position(scen, rng: np.random.Generator) -> np.ndarray:
    """A random free-cell position within R_comm of at least one MD (10,000 draws, else MD 0's)."""
    p = scen.params
    for _ in range(10_000):
        q = rng.uniform(0, p.S, 2)
        if scen.grid.is_free(scen.grid.cell_of(q)) and np.any(np.hypot(*(scen.mds - q).T) <= p.R_comm):
            return q
    return scen.mds[0]


def installed_package(site: Path, package: str, modules: dict[str, str], dist: str, *, entry_points: str) -> Path:
    """``site/package`` (an empty ``__init__.py`` and ``modules``: file stem -> source) and
    the ``.dist-info`` of distribution ``dist`` declaring ``entry_points``: a plug-in as pip
    installs it. Returns ``site``."""
    pkg = site / package
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    for stem, source in modules.items():
        (pkg / f"{stem}.py").write_text(source)
    dist_info(site, dist, entry_points=entry_points)
    return site


def dist_info(site: Path, dist: str, version: str = "0.1", *, entry_points: str | None = None,
              record: list[str] | None = None) -> Path:
    """``site/DIST-VERSION.dist-info`` as an installed distribution has it: METADATA, and
    ``entry_points.txt`` (its text) and ``RECORD`` (the files it owns) when given."""
    info = site / f"{dist.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n")
    if entry_points is not None:
        (info / "entry_points.txt").write_text(entry_points)
    if record is not None:
        (info / "RECORD").write_text("".join(f"{f},,\n" for f in (*record, f"{info.name}/METADATA", f"{info.name}/RECORD")))
    return info


def load_script(name: str):
    """The module ``scripts/NAME.py``, its folder on ``sys.path`` as when it is run."""
    if str(SCRIPTS) not in sys.path:
        sys.path.insert(0, str(SCRIPTS))
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_cli(*argv) -> tuple[int, str, str]:
    """``uavfog ARGV`` in this process (``compare.cli.main``): exit code, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()
