"""Helpers shared by the test modules (one place; test modules never import each other).

The scenario factory is ``compare.testing.make_scenario`` (the one users get); here live
the shipped Moving AI maps, random ``paper`` grids and the path checks of the planner
tests, random UAV positions, the cheap heuristic settings of the mission tests, the
command line run in this process (``run_cli``), the repository's scripts as modules
(``load_script``), a deadline that passes after a given number of looks
(``PassesAfter``), and the environments' helpers (actions outside a space, an
environment's scenario by seed, the final ``L`` of vector and single environments).
"""

from __future__ import annotations

import contextlib
import heapq
import importlib.util
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from formulations.core.deadline import Deadline
from formulations.core.grid import Grid
from formulations.core.model import trajectory_value
from formulations.core.termination import Termination
from formulations.data import movingai_dir
from formulations.mission import run as mission
from formulations.mission.request import resolve_mission
from heuristics.assignment import ca, pso

#: The Moving AI maps shipped in the package.
MOVINGAI = movingai_dir()
#: The repository and its scripts (``scripts/``).
ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "scripts"

#: CA stopped after 8 iterations: the stop and global searches solve many positions, and
#: their tests compare two searches run with the same settings, not CA's quality.
FAST_CA = ca.CaSettings(termination=Termination(max_iterations=8, patience=5))
#: 12 iterations: runs long enough for the replay tests to have steps worth replaying.
REPLAY_CA = ca.CaSettings(termination=Termination(max_iterations=12, patience=5))
REPLAY_PSO = pso.PsoSettings(termination=Termination(max_iterations=12, patience=5))


def check_iteration_budgets(cut, full, budgets, L_glob: float, values: dict) -> None:
    """A placement search that ``termination.max_iterations`` stops (``formulations.mission.bestfirst``):
    ``cut(k)`` runs it with budget k, ``full`` is its run without one, ``L_glob`` and ``values``
    the brute force's optimum and its value at every index. At each budget of ``budgets``
    (increasing): the same answer and bound at a second call (a cut by work, not by the
    clock), the budget spent and said, a bound below the brute force and an answer above it,
    the bound only rising and the answer only falling with the budget; once the budget covers
    the full run's iterations, the full run's answer."""
    previous = None
    for k in budgets:
        res, again = cut(k), cut(k)
        assert (res.L, res.lower_bound, res.solved, res.status) == (again.L, again.lower_bound, again.solved, again.status)
        assert res.n_iterations == k and "iteration budget" in res.message
        assert res.lower_bound <= L_glob <= res.L and all(values[i] == v for i, v in res.solved.items())
        if previous is not None:
            assert res.lower_bound >= previous.lower_bound and res.L <= previous.L
        previous = res
    enough = cut(full.n_iterations)
    assert (enough.L, enough.lower_bound, enough.status, enough.message) == (full.L, full.lower_bound, full.status, full.message)


class PassesAfter(Deadline):
    """A deadline that has passed from its ``looks``-th look on (``expired``, ``tick`` and
    ``remaining`` look): a cut at a chosen point of a run, the same on any machine.
    ``remaining`` is an hour until then, 0 after; ``seen`` counts the looks."""

    def __init__(self, looks: int):
        super().__init__(3600.0)
        self.looks, self.seen = looks, 0

    def expired(self) -> bool:
        self.seen += 1
        return self.seen >= self.looks

    def remaining(self) -> float:
        return 0.0 if self.expired() else 3600.0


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


def corners_seen(grid: Grid, point) -> np.ndarray:
    """The indices of the visibility graph's corners that ``point`` (a cell centre, cell
    units) sees along a segment tangent at the corner, by ``euclid.Sight`` on every corner:
    the reference of the compiled point scan (``euclid._visible_corners``)."""
    from formulations.paths import euclid

    vg = euclid.visibility_graph(grid)
    point = np.asarray(point, dtype=float)
    d = vg.corners - point
    candidates = np.flatnonzero(vg.kinds * d[:, 0] * d[:, 1] <= 0)
    seen = ~euclid.Sight(grid).blocked(np.repeat(point[None], len(candidates), axis=0), vg.corners[candidates])
    return candidates[seen]


def euclid_reference(grid: Grid, start, goal) -> float:
    """The Euclidean bound's length (cells) without the per-grid query tables: scipy's
    Dijkstra over the visibility graph's corners plus start and goal, linked to the corners
    they see (``corners_seen``) and to each other if ``euclid.Sight`` finds the segment free."""
    from scipy import sparse
    from scipy.sparse import csgraph

    from formulations.paths import euclid

    vg = euclid.visibility_graph(grid)
    n = len(vg.corners)
    s, g = np.asarray(start, dtype=float) + 0.5, np.asarray(goal, dtype=float) + 0.5
    rows = [np.repeat(np.arange(n), np.diff(vg.indptr))]
    cols = [vg.indices]
    for node, p in ((n, s), (n + 1, g)):
        seen = corners_seen(grid, p)
        rows += [np.full(len(seen), node), seen]
        cols += [seen, np.full(len(seen), node)]
    if not euclid.Sight(grid).blocked(s, g)[0]:
        rows.append(np.array([n]))
        cols.append(np.array([n + 1]))
    nodes = np.vstack([vg.corners, s, g])
    u, v = np.concatenate(rows), np.concatenate(cols)
    graph = sparse.csr_matrix((np.hypot(*(nodes[u] - nodes[v]).T), (u, v)), shape=(n + 2, n + 2))
    return float(csgraph.dijkstra(graph, directed=False, indices=n)[n + 1])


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


def reference_lengths(scen, start=None) -> np.ndarray:
    """``l(q)`` by a Dijkstra written here: 8 moves of 1 / sqrt 2 cells, a diagonal only when
    both side cells are free, from the cell of ``start`` (default the UAV start), plus the
    leg from ``start`` to that cell's centre."""
    blocked, a = scen.grid.blocked, scen.grid.cell
    q0 = scen.uav_start if start is None else np.asarray(start, dtype=float)
    W, H = blocked.shape
    free = lambda x, y: 0 <= x < W and 0 <= y < H and not blocked[x, y]
    c0 = tuple(int(v) for v in np.floor(q0 / a))
    dist = np.full((W, H), np.inf)
    dist[c0] = 0.0
    heap = [(0.0, c0)]
    while heap:
        d, (x, y) = heapq.heappop(heap)
        if d > dist[x, y]:
            continue
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if (dx or dy) and free(x + dx, y + dy) and free(x + dx, y) and free(x, y + dy):
                    nd = d + math.hypot(dx, dy)
                    if nd < dist[x + dx, y + dy] - 1e-12:
                        dist[x + dx, y + dy] = nd
                        heapq.heappush(heap, (nd, (x + dx, y + dy)))
    lead = math.dist(q0, (np.array(c0) + 0.5) * a)
    return lead + a * dist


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


def continuous_optimum(scen, site, link, *, starts: int = 4, rng=0) -> float:
    """``min`` of the model's objective over the continuous variables at fixed integer sites
    ``site``: an oracle independent of uavfog's solvers (no percell, NLP or MILP code).

    scipy's SLSQP from ``starts`` points of the unit cube (its corner of largest values
    first, then uniform draws), the variables mapped linearly onto their bounds: channels
    and UAV powers of offloaded tasks, UAV frequencies of UAV tasks, powers of MDs with an
    offloaded task, frequencies of MDs with a local task; the two budgets are linear
    constraints. The objective is ``formulations.core.model.objective``; each SLSQP answer is
    clipped into the cube and kept only if ``evaluate`` finds it feasible. inf when none is.
    """
    from scipy.optimize import minimize

    from formulations.core.model import MD, UAV, Decision, evaluate, objective

    site = np.asarray(site, dtype=np.int64)
    p, n, K = scen.params, scen.n_tasks, scen.K
    off, on_uav = np.flatnonzero(site != MD), np.flatnonzero(site == UAV)
    md_off = np.unique(scen.task_md[off])
    md_local = np.unique(scen.task_md[site == MD])
    blocks = [(off, "channels", p.C_min, p.C_max), (off, "p_uav", p.p_uav_min, p.p_uav_max),
              (on_uav, "f_uav", p.f_uav_min, p.f_uav_max), (md_off, "p_md", p.p_md_min, p.p_md_max),
              (md_local, "f_md", p.f_md_min, p.f_md_max)]
    sizes = {"channels": n, "p_uav": n, "f_uav": n, "p_md": K, "f_md": K}
    cuts = np.cumsum([0] + [len(idx) for idx, *_ in blocks])

    def decision(z):
        """The decision(s) of unit-cube point(s) ``z`` (dim,) or (m, dim)."""
        lead = z.shape[:-1]
        values = {name: np.zeros(lead + (size,)) for name, size in sizes.items()}
        for (idx, name, lo, hi), a, b in zip(blocks, cuts[:-1], cuts[1:]):
            values[name][..., idx] = lo + np.clip(z[..., a:b], 0.0, 1.0) * (hi - lo)
        return Decision(site=np.broadcast_to(site, lead + (n,)), **values)

    def value_and_gradient(z):
        """The objective at ``z`` and its one-sided difference gradient (stepping away from
        the nearer face of the cube), in one population call."""
        step = np.where(z > 0.5, -1e-7, 1e-7)
        points = np.vstack([z, z + np.diag(step)])
        values = objective(scen, decision(points), link)
        return float(values[0]), (values[1:] - values[0]) / step

    def budget(block, total):
        """``total - sum`` of one block's values >= 0: linear in ``z``, with its gradient."""
        a, b = cuts[block], cuts[block + 1]
        lo, hi = blocks[block][2], blocks[block][3]
        gradient = np.zeros(int(cuts[-1]))
        gradient[a:b] = -(hi - lo)
        return {"type": "ineq", "fun": lambda z: total - np.sum(lo + z[a:b] * (hi - lo)), "jac": lambda z: gradient}

    dim = int(cuts[-1])
    if dim == 0:
        d = decision(np.zeros(0))
        return float(objective(scen, d, link)) if bool(evaluate(scen, d, link=link).feasible) else np.inf
    gen = np.random.default_rng(rng)
    best = np.inf
    for z0 in [np.ones(dim)] + [gen.uniform(size=dim) for _ in range(starts - 1)]:
        sol = minimize(value_and_gradient, z0, jac=True, method="SLSQP",
                       bounds=[(0.0, 1.0)] * dim, constraints=[budget(0, p.N_c), budget(2, p.F_U)],
                       options={"ftol": 1e-13, "maxiter": 500})
        d = decision(sol.x)
        ev = evaluate(scen, d, link=link)
        if bool(ev.feasible):
            best = min(best, float(ev.objective))
    return best


def site_brute_force(scen, link, *, starts: int = 4) -> float:
    """min over every allowed integer site vector (at most ``floor(F_U / f_uav_min)`` UAV
    tasks) of ``continuous_optimum``: the batch optimum by enumeration, for tiny batches."""
    import itertools

    from formulations.core.feasibility import allowed_sites, max_uav_tasks

    allowed = [np.flatnonzero(a) for a in allowed_sites(scen, link)]
    best = np.inf
    for site in itertools.product(*allowed):
        site = np.array(site, dtype=np.int64)
        if np.sum(site == 1) <= max_uav_tasks(scen):
            best = min(best, continuous_optimum(scen, site, link, starts=starts))
    return best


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


def run_cli_json(*argv) -> tuple[int, dict | None, str]:
    """``run_cli(*ARGV, "--json")``: exit code, stdout read as the one JSON object (None on a
    non-zero exit), stderr."""
    code, out, err = run_cli(*argv, "--json")
    return code, (json.loads(out) if code == 0 else None), err


def run_process(*args, cwd=None, paths=(), env: dict | None = None, timeout: float = 300,
                ok: bool = False) -> subprocess.CompletedProcess:
    """``python ARGS`` in a fresh process (``-m uavfog ...`` for the command line, ``-c CODE``,
    a script), from ``cwd`` (default: the repository), with ``paths`` (folders of installed
    plug-ins or example packages) and the repository on ``PYTHONPATH``, matplotlib on
    ``Agg`` and ``env``'s variables set. ``ok``: assert it exits 0, showing its output when
    it does not."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([*map(str, paths), str(ROOT)]), "MPLBACKEND": "Agg",
           **(env or {})}
    proc = subprocess.run([sys.executable, *map(str, args)], cwd=ROOT if cwd is None else cwd, env=env,
                          capture_output=True, text=True, timeout=timeout, check=False)
    if ok:
        assert proc.returncode == 0, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    return proc


def fly(scenario, method=None, **inputs):
    """A mission through its request: ``resolve_mission(scenario, method, **inputs)`` run by
    the one entry point ``formulations.mission.run.run``."""
    return mission.run(resolve_mission(scenario, method, **inputs))


def out_of_space(space) -> list:
    """Actions outside the Gymnasium space ``space``: wrong type, dtype, shape or range."""
    from gymnasium import spaces

    if isinstance(space, spaces.Discrete):
        n = int(space.n)
        return [-1, n, n + 7, -(2**40), 0.0, float(n - 1), True, np.array([0]), np.int64(-1), "0", None]
    nvec = np.asarray(space.nvec)
    return [np.array([], dtype=np.int64), np.full(nvec.shape, -1), nvec.copy(), np.zeros(nvec.shape, dtype=float),
            np.zeros(nvec.size + 1, dtype=np.int64), np.zeros((1, nvec.size), dtype=np.int64), [0] * (nvec.size - 1),
            np.zeros(nvec.shape, dtype=bool), None]


_SCENARIOS: dict = {}


def scenario_of(env, scenario_seed: int):
    """The scenario of ``scenario_seed`` under ``env``'s preset and overrides, generated once."""
    key = (id(env), scenario_seed)
    if key not in _SCENARIOS:
        env.reset(seed=0, options={"scenario_seed": scenario_seed})
        _SCENARIOS[key] = env.scenario
    return _SCENARIOS[key]


def vector_and_single_L(vector, make, seeds, actions) -> tuple[list, list]:
    """The final ``L`` of each sub-environment of ``vector([make] * len(seeds))`` reset with
    ``seeds`` and stepped with the rows of ``actions`` (one action per sub-environment), and
    of a single ``make()`` played the same way on each seed."""
    import gymnasium

    venv = vector([make for _ in seeds], autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP)
    L_vec = [None] * len(seeds)
    try:
        venv.reset(seed=list(seeds))
        for step in actions:
            _, _, term, _, info = venv.step(np.array(step))
            for k in range(len(seeds)):
                if term[k] and L_vec[k] is None:
                    L_vec[k] = float(info["final_info"]["L"][k])
    finally:
        venv.close()
    L_single = []
    for k, seed in enumerate(seeds):
        single = make()
        single.reset(seed=seed)
        for step in actions:
            *_, term, _, info = single.step(np.asarray(step[k]) if np.ndim(step[k]) else step[k])
            if term:
                break
        L_single.append(info["L"])
    return L_vec, L_single


def play_episode(env, act, *, scenario, seed: int = 0) -> tuple[float, int, dict]:
    """Reset ``env`` to ``scenario`` and play ``act(info, k)`` (the action of step k) until
    the episode ends: the undiscounted return, the steps and the last info; fails past
    ``env.max_steps`` steps or on a truncation."""
    _, info = env.reset(seed=seed, options={"scenario": scenario})
    total, k = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(act(info, k))
        total += reward
        k += 1
        assert not truncated and k <= env.max_steps
        if terminated:
            return total, k, info


def exported(entries, tmp_path: Path, version: str) -> Path:
    """The folder ``bench export`` writes for a ``version`` set file holding ``entries``
    (``tmp_path/one.json``, exported to ``tmp_path/x``); the export must succeed."""
    from compare.benchset import release

    path = tmp_path / "one.json"
    path.write_text(release.dumps(list(entries), built={}, version=version))
    code, _, err = run_cli("bench", "export", "--set", path, "--out", tmp_path / "x")
    assert code == 0, err
    return tmp_path / "x"
