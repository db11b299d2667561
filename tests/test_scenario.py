"""Scenario generation, the JSON format and its validation, and the Moving AI loader."""

from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from compare.commands.scenario import parse_set_option
from formulations.core import scenario as sc
from formulations.core.errors import InputError
from formulations.core.grid import load_movingai, load_movingai_scen

BAD = Path(__file__).parent / "data" / "bad"


@pytest.mark.parametrize("preset", ["paper", "small"])
def test_same_seed_same_bytes_different_seed_differs(tmp_path, preset):
    paths = []
    for name, seed in (("a", 11), ("b", 11), ("c", 12)):
        out = tmp_path / f"{name}.json"
        assert main(["scenario", "--preset", preset, "--seed", str(seed), "--out", str(out)]) == 0
        paths.append(out.read_bytes())
    assert paths[0] == paths[1]
    assert paths[0] != paths[2]


def test_round_trip_is_exact(tmp_path):
    scen = sc.generate(sc.preset_params("paper"), 4, preset="paper")
    sc.save(scen, tmp_path / "s.json")
    back = sc.load(tmp_path / "s.json")
    assert sc.dumps(back) == sc.dumps(scen)
    assert np.array_equal(back.grid.blocked, scen.grid.blocked)
    assert np.array_equal(back.s, scen.s) and np.array_equal(back.mds, scen.mds)


@pytest.mark.parametrize("seed", range(5))
def test_generation_follows_model_section_1_and_2(seed):
    p = sc.preset_params("paper")
    scen = sc.generate(p, seed, preset="paper")
    n_obstacles = int(scen.grid.blocked.sum())
    assert p.N_o_min <= n_obstacles <= p.N_o_max
    assert scen.grid.blocked.shape == (100, 100) and scen.grid.cell == 100.0
    assert np.all((scen.uav_start >= 0) & (scen.uav_start <= p.S / 2))
    assert scen.grid.is_free(scen.grid.cell_of(scen.uav_start))
    assert np.all(scen.grid.is_free(scen.grid.cell_of(scen.mds)))
    assert len(scen.mds) == 50
    assert np.array_equal(scen.c, 1000.0 * scen.s)
    assert p.eps_min <= scen.params.eps <= p.eps_max
    assert np.all(np.diff(scen.task_md) >= 0)


def test_task_statistics_match_the_model():
    """Over 200 paper batches: ~35 tasks per batch, mean input 1 Mbit, mean output 0.1 Mbit."""
    scens = [sc.generate(sc.preset_params("paper"), seed) for seed in range(200)]
    counts = np.array([s.n_tasks for s in scens])
    s = np.concatenate([x.s for x in scens])
    o = np.concatenate([x.o for x in scens])
    assert abs(counts.mean() - 35.0) < 4 * np.sqrt(35.0 / 200)
    assert abs(s.mean() / 1e6 - 1) < 4 / np.sqrt(len(s))
    assert abs(o.mean() / 1e5 - 1) < 4 / np.sqrt(len(o))


def test_small_preset_keeps_every_md_in_range():
    from formulations.core.model import links

    for seed in range(20):
        scen = sc.generate(sc.preset_params("small"), seed)
        assert scen.K == 3 and scen.params.G == 20
        assert int(scen.grid.blocked.sum()) == 60
        assert np.all(links(scen).can_offload)


def test_eps_option_fixes_weight_without_changing_the_world():
    p = sc.preset_params("paper")
    a = sc.generate(p, 9)
    b = sc.generate(p, 9, eps=0.3)
    assert b.params.eps == 0.3
    assert np.array_equal(a.s, b.s) and np.array_equal(a.mds, b.mds)


def test_set_overrides_are_applied_and_checked():
    p = sc.preset_params("small", parse_set_option(["K=5", "link_model=blocked"]))
    assert p.K == 5 and p.link_model == "blocked"
    with pytest.raises(InputError, match="K"):
        sc.preset_params("small", {"K": -1})
    with pytest.raises(InputError, match="nope"):
        sc.preset_params("small", {"nope": 1})


BAD_FILES = sorted(BAD.glob("*.json"))


def test_bad_corpus_is_large_enough():
    assert len(BAD_FILES) >= 20


@pytest.mark.parametrize("path", BAD_FILES, ids=lambda p: p.stem)
def test_bad_scenario_rejected_with_exit_2_naming_the_field(path, tmp_path, capsys):
    field = path.stem.split("--")[0]
    decision = tmp_path / "d.json"
    decision.write_text("{}")
    code = main(["evaluate", str(path), str(decision), "--json"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert field in err, err
    with pytest.raises(InputError):
        sc.load(path)


def test_map_scenario(movingai_dir, tmp_path):
    out = tmp_path / "m.json"
    assert main(["scenario", "--preset", "paper", "--seed", "1", "--map", str(movingai_dir / "Paris_0_256.map"),
                 "--out", str(out)]) == 0
    scen = sc.load(out)
    grid = load_movingai(movingai_dir / "Paris_0_256.map")
    assert scen.params.G == 256
    assert np.array_equal(scen.grid.blocked, grid.blocked)


def count_free_characters(path: Path) -> int:
    lines = path.read_text().splitlines()
    rows = lines[lines.index("map") + 1:]
    return sum(ch in ".G" for row in rows for ch in row.strip())


@pytest.mark.parametrize("name", ["Berlin_0_256", "Boston_0_256", "London_0_256", "Paris_0_256", "Berlin_0_512", "Boston_0_1024"])
def test_movingai_loader_free_cells(movingai_dir, name):
    path = movingai_dir / f"{name}.map"
    grid = load_movingai(path)
    side = int(name.rsplit("_", 1)[1])
    assert (grid.width, grid.height) == (side, side)
    assert grid.n_free == count_free_characters(path)
    rows = load_movingai_scen(movingai_dir / f"{name}.map.scen")
    starts = np.array([r.start for r in rows])
    goals = np.array([r.goal for r in rows])
    assert np.all(grid.is_free(starts)) and np.all(grid.is_free(goals))


def test_movingai_loader_rejects_malformed(tmp_path):
    bad = tmp_path / "bad.map"
    bad.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n..\n")
    with pytest.raises(InputError, match="rows"):
        load_movingai(bad)
    bad.write_text("type octile\nheight 1\nwidth 3\nmap\n.X.\n")
    with pytest.raises(InputError, match="unknown"):
        load_movingai(bad)


# --- md_layout, flight_model and files written before them ---------------------------------


def _uniform_reference(params, seed):
    """The documented draw order of the uniform layout, re-implemented (docs/model.md section 1)."""
    rng = np.random.default_rng(seed)
    G = params.G
    n = int(rng.integers(params.N_o_min, params.N_o_max + 1))
    flat = rng.choice(G * G, size=n, replace=False)
    blocked = np.zeros((G, G), dtype=bool)
    blocked[flat // G, flat % G] = True

    def free_point(side):
        while True:
            p = rng.uniform(0.0, side, size=2)
            c = np.floor(p / params.a).astype(int)
            if not blocked[c[0], c[1]]:
                return p

    start = free_point(params.S / 2)
    mds = np.array([free_point(params.S) for _ in range(params.K)])
    counts = rng.poisson(params.lam, size=params.K)
    s = rng.exponential(params.s_mean, size=counts.sum())
    return start, mds, counts, s


@pytest.mark.parametrize("seed", [0, 3])
def test_uniform_layout_keeps_the_documented_draws(seed):
    params = sc.preset_params("paper")
    scen = sc.generate(params, seed, preset="paper")
    start, mds, counts, s = _uniform_reference(params, seed)
    np.testing.assert_array_equal(scen.uav_start, start)
    np.testing.assert_array_equal(scen.mds, mds)
    np.testing.assert_array_equal(np.bincount(scen.task_md, minlength=params.K), counts)
    np.testing.assert_array_equal(scen.s, s)


def test_clustered_layout_is_deterministic_in_bounds_and_clustered():
    params = sc.preset_params("paper", {"md_layout": "clustered"})
    a, b = sc.generate(params, 5), sc.generate(params, 5)
    assert sc.dumps(a) == sc.dumps(b)
    assert sc.dumps(a) != sc.dumps(sc.generate(params, 6))
    S = params.S
    assert np.all((a.mds >= 0) & (a.mds < S))
    assert np.all(a.grid.is_free(a.grid.cell_of(a.mds)))
    # the parents are the first draws after the UAV start; every MD lies near one of them
    rng = np.random.default_rng(5)
    n = int(rng.integers(params.N_o_min, params.N_o_max + 1))
    rng.choice(params.G**2, size=n, replace=False)
    while True:
        p = rng.uniform(0.0, S / 2, size=2)
        if a.grid.is_free(a.grid.cell_of(p)):
            break
    parents = rng.uniform(0.0, S, size=(params.cluster_parents, 2))
    d = np.min(np.hypot(*(a.mds[:, None] - parents[None]).transpose(2, 0, 1)), axis=1)
    assert np.median(d) < 2 * params.cluster_sigma  # uniform MDs would be ~2 km from the nearest parent
    uniform = sc.generate(sc.preset_params("paper"), 5)
    assert np.median(np.min(np.hypot(*(uniform.mds[:, None] - parents[None]).transpose(2, 0, 1)), axis=1)) > np.median(d)
    # the world apart from the MDs is the uniform layout's
    np.testing.assert_array_equal(a.grid.blocked, uniform.grid.blocked)
    np.testing.assert_array_equal(a.uav_start, uniform.uav_start)


def test_a_file_written_before_the_new_parameters_still_loads(tmp_path):
    import json

    scen = sc.generate(sc.preset_params("paper"), 2, preset="paper")
    obj = json.loads(sc.dumps(scen))
    assert sc.OMITTED_AT_DEFAULT <= sc.OPTIONAL_PARAMS and not sc.OMITTED_AT_DEFAULT & set(obj["params"])
    for key in sc.OPTIONAL_PARAMS - sc.OMITTED_AT_DEFAULT:
        del obj["params"][key]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(obj))
    old = sc.load(path)
    assert sc.dumps(old) == sc.dumps(scen)  # the defaults are what it was generated with
    # a key that always existed is still required
    del obj["params"]["R_comm"]
    path.write_text(json.dumps(obj))
    with pytest.raises(InputError, match="R_comm: missing"):
        sc.load(path)


@pytest.mark.parametrize("key,value", [("flight_model", "jet"), ("md_layout", "ring"), ("md_layout", 3),
                                       ("cluster_parents", 0), ("cluster_parents", 2.5), ("cluster_sigma", 0.0),
                                       ("U_tip", 0.0), ("v0_hover", -1.0), ("P0", float("inf")), ("rotor_area", -0.1)])
def test_new_parameters_are_validated(key, value):
    with pytest.raises(InputError, match=key):
        sc.preset_params("paper", {key: value})


def test_params_defaults_are_the_paper_preset():
    """The Params docstring says its defaults are the paper preset: every field, M included."""
    from dataclasses import fields

    from formulations.core.model import Params

    paper = sc.preset_params("paper")
    assert {f.name: getattr(Params(), f.name) for f in fields(Params)} == {f.name: getattr(paper, f.name) for f in fields(Params)}
