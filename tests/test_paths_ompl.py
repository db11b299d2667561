"""OMPL planners: exact closed-cell motion checks, flyable shortcut paths, seeds, the bound chain."""

from __future__ import annotations


import numpy as np
import pytest

from formulations.paths import euclid as pu
from heuristics.paths import ompl as po
from formulations.core.grid import load_movingai
from formulations.core.termination import Termination
from formulations.paths.graph import ClosedCells
from tests.support import MOVINGAI, assert_flyable, assert_scored, connected_pair, paper_grid, run_process

#: The default kind of budget: iterations only, so runs are reproducible.
BUDGET = dict(termination=Termination(max_iterations=8000))


def test_closed_cells_agrees_with_the_grid_segment_test():
    rng = np.random.default_rng(3)
    grid = paper_grid(rng, size=40)
    a = rng.uniform(0, 40, (3000, 2))
    b = np.clip(np.where(rng.random((3000, 1)) < 0.5, a + rng.uniform(-3, 3, (3000, 2)), rng.uniform(0, 40, (3000, 2))), 0, 40)
    a[:1000], b[:1000] = np.round(a[:1000] * 2) / 2, np.round(b[:1000] * 2) / 2  # centres, lines, corners
    checker = ClosedCells(grid)
    got = np.array([checker.hits(*p, *q) for p, q in zip(a, b)])
    np.testing.assert_array_equal(got, grid.segments_hit(a, b, closed=True))


@pytest.mark.parametrize("planner", sorted(po.PLANNERS))
def test_paths_are_flyable_scored_and_above_the_euclidean_bound(planner):
    rng = np.random.default_rng(8)
    grid = paper_grid(rng, size=40)
    start, goal = connected_pair(rng, grid, 10, 30)
    res = po.plan(grid, start, goal, settings=po.OmplSettings(planner=planner, termination=Termination(max_iterations=3000)), rng=1)
    assert res.status == "feasible"
    assert_flyable(grid, res.path, start, goal)
    assert_scored(res, grid)
    assert pu.plan(grid, start, goal).length <= res.length + 1e-9


def test_same_seed_same_path():
    rng = np.random.default_rng(4)
    grid = paper_grid(rng, size=50)
    start, goal = connected_pair(rng, grid, 15, 40)
    settings = po.OmplSettings(planner="rrtstar", **BUDGET)
    first = po.plan(grid, start, goal, settings=settings, rng=12)
    again = po.plan(grid, start, goal, settings=settings, rng=np.random.default_rng(12))
    assert first.status == "feasible"
    np.testing.assert_array_equal(first.path, again.path)
    other = po.plan(grid, start, goal, settings=settings, rng=13)
    assert not np.array_equal(first.path, other.path)


def test_bound_chain_on_a_real_map_in_metres():
    grid = load_movingai(MOVINGAI / "Paris_0_256.map")
    from formulations.core.grid import Grid

    grid = Grid(grid.blocked, 100.0)  # a scenario-like grid in metres
    start, goal = connected_pair(np.random.default_rng(1), grid, 60, 100)
    res = po.plan(grid, start, goal, settings=po.OmplSettings(planner="bitstar", termination=Termination(max_iterations=5000)), rng=2)
    assert res.status == "feasible"
    assert_flyable(grid, res.path, start, goal)
    assert_scored(res, grid)
    assert pu.plan(grid, start, goal).length <= res.length + 1e-9


def test_no_output_and_no_leak_warning_at_exit():
    code = (
        "import numpy as np; from formulations.core.grid import Grid; from heuristics.paths import ompl as po;"
        "from formulations.core.termination import Termination;"
        "r = po.plan(Grid(np.zeros((10, 10), bool)), (1, 1), (8, 7), settings=po.OmplSettings(termination=Termination(max_iterations=500)), rng=1);"
        "assert r.status == 'feasible'"
    )
    done = run_process("-c", code, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "" and done.stderr == ""


def test_unknown_planner_is_an_input_error():
    from formulations.core.errors import InputError

    grid = paper_grid(np.random.default_rng(0), size=10)
    with pytest.raises(InputError, match="planner: must be one of"):
        po.plan(grid, (0, 0), (1, 1), settings=po.OmplSettings(planner="prm"))


def test_tighten_never_lengthens_and_stays_flyable():
    from formulations.core.grid import Grid
    from formulations.paths.graph import tighten

    rng = np.random.default_rng(6)
    grid = paper_grid(rng, size=30)
    grid = Grid(grid.blocked, 10.0)
    start, goal = connected_pair(rng, grid, 10, 25)
    from formulations.paths import exact as pe

    cells = pe.plan(grid, start, goal, settings=pe.ExactPathSettings(octile=True)).path / grid.cell
    taut = tighten(grid, cells)
    length = lambda p: np.sum(np.hypot(*np.diff(p, axis=0).T))  # noqa: E731
    assert length(taut) < length(cells) - 1e-6
    assert length(taut) >= pu.plan(grid, start, goal).length / grid.cell - 1e-9
    assert_flyable(grid, taut * grid.cell, start, goal)


def test_the_printed_seed_replays_the_run(capsys, tmp_path):
    """``--seed 1`` printed ``"seed": 1016164991`` (OMPL's own seed), and that seed gave
    another path. The printed seed is the run's: given back, the same R and path; a run
    without ``--seed`` prints a drawn one that replays it too."""
    import json

    from compare.cli import main
    from compare.testing import make_scenario
    from formulations.core import scenario as sc

    path = tmp_path / "s.json"
    sc.save(make_scenario("small", seed=2), path)

    def plan(*seed):
        assert main(["plan", str(path), "--planner", "ompl", "--option", "termination.max_iterations=2000", *seed, "--json"]) == 0
        return json.loads(capsys.readouterr().out)

    first = plan("--seed", "1")
    assert first["seed"] == 1 and first["status"] == "feasible"
    unseeded = plan()
    for run in (first, unseeded):
        again = plan("--seed", str(run["seed"]))
        assert (again["R"], again["path"], again["seed"]) == (run["R"], run["path"], run["seed"])
