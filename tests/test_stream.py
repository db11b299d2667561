"""The stream model (docs/model.md section 11): epoch batches, epoch length, moves, the
flight energy of an epoch, and one epoch of staying is today's batch at the start."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from compare.testing import make_scenario
from formulations.core import flight
from formulations.core import scenario as scenario_io
from formulations.core.errors import InputError
from formulations.core.model import Params
from formulations.mission.tdo import slot_solver
from formulations.stream.model import HOVER, START, Stream, epoch_seconds, trajectory_result
from formulations.stream.nodes import Nodes


def test_one_epoch_of_staying_is_todays_batch_at_the_start():
    """Epoch 0 is the scenario's batch: its S is today's ``best`` objective at q0, the same float,
    and J = S under paper flight (hovering is free)."""
    scen = make_scenario("small", 4)
    stream = Stream(scen, 1)
    assert stream.batch(0) is scen
    nodes = Nodes(stream, "best", seed=0)
    result = trajectory_result(stream, [START], nodes.values([(0, START)]), nodes=nodes, policy="stay", solve_time_s=0.0)
    today = slot_solver("best", scen, seed=0)(scen.uav_start)
    assert result.S[0] == today.objective and result.J == today.objective
    assert result.cells[0, 0].tolist() == list(START) and np.array_equal(result.positions[0, 0], scen.uav_start)


def _tasks(batch):
    return batch.task_md.tolist(), batch.s.tolist(), batch.o.tolist()


def test_an_epochs_batch_does_not_depend_on_the_horizon():
    scen = make_scenario("small", 2)
    short, long = Stream(scen, 2), Stream(scen, 9)
    assert _tasks(short.batch(1)) == _tasks(long.batch(1))
    assert _tasks(long.batch(1)) != _tasks(long.batch(2)) != _tasks(scen)
    assert np.array_equal(long.batch(5).mds, scen.mds) and long.batch(5).params == scen.params


def test_epoch_batches_follow_the_task_process():
    """400 epochs of K = 3 MDs at lam = 1: the mean count per epoch is K lam, the mean input
    s_mean (within 4 standard errors), work c = cycles_per_bit * s."""
    scen = make_scenario("small", 5)
    stream = Stream(scen, 400)
    batches = [stream.batch(e) for e in range(1, 401)]
    counts = np.array([b.n_tasks for b in batches])
    K, lam = scen.K, scen.params.lam
    assert abs(counts.mean() - K * lam) < 4 * math.sqrt(K * lam / 400)
    s = np.concatenate([b.s for b in batches])
    assert abs(s.mean() - scen.params.s_mean) < 4 * scen.params.s_mean / math.sqrt(len(s))
    assert all(np.array_equal(b.c, scen.params.cycles_per_bit * b.s) for b in batches)


def test_a_scenario_without_a_seed_streams_from_its_file_hash():
    scen = make_scenario("small", 2)
    unseeded = replace(scen, seed=None)
    first, again = Stream(unseeded, 3).batch(2), Stream(replace(scen, seed=None), 3).batch(2)
    assert _tasks(first) == _tasks(again) != _tasks(Stream(scen, 3).batch(2))


def test_the_epoch_defaults_to_one_diagonal_move_in_whole_slots():
    p = Params()
    assert epoch_seconds(p) == math.ceil(math.sqrt(2) * p.a / (p.v_max * p.L)) * p.L
    assert epoch_seconds(p.with_(epoch_s=20.0)) == 20.0
    with pytest.raises(InputError, match="epoch_s"):
        Stream(make_scenario("small", 1, epoch_s=10.0), 3)


def test_a_scenario_file_leaves_out_an_unset_epoch_length():
    scen = make_scenario("small", 1)
    assert '"epoch_s"' not in scenario_io.dumps(scen)
    timed = make_scenario("small", 1, epoch_s=30.0)
    text = scenario_io.dumps(timed)
    assert '"epoch_s":30.0' in text
    assert scenario_io.from_json_dict(json.loads(text)).params.epoch_s == 30.0


def test_rotary_moving_costs_less_than_hovering_and_paper_hovering_is_free():
    """Per epoch (one diagonal move, 142 slots): rotary hovering is P(0) for the whole epoch,
    a diagonal move P(v_max) for all of it, a straight move P(v_max) for 100 slots then P(0)."""
    for model in ("paper", "rotary"):
        p = Params(flight_model=model)
        epoch = epoch_seconds(p)
        hover, straight, diagonal = (flight.epoch_energy(p, t, epoch) for t in (0, 100, 142))
        if model == "paper":
            assert hover == 0 and straight == pytest.approx(100 * 0.5 * p.M * p.L * p.v_max ** 2)
        else:
            P0, Pv = flight.propulsion_power(p, 0.0), flight.propulsion_power(p, p.v_max)
            assert hover == pytest.approx(P0 * epoch) and diagonal == pytest.approx(Pv * 142 * p.L)
            assert straight == pytest.approx(Pv * 10.0 + P0 * (epoch - 10.0))
            assert diagonal < straight < hover


def _corner(scen):
    """A free cell with a free diagonal neighbour whose side cell is blocked."""
    g = scen.grid
    for x in range(1, g.width - 1):
        for y in range(1, g.height - 1):
            if not g.blocked[x, y] and not g.blocked[x + 1, y + 1] and g.blocked[x + 1, y]:
                return (x, y), (x + 1, y + 1)
    raise AssertionError("no corner in this grid")


def test_trajectories_follow_the_move_rules():
    scen = make_scenario("small", 1)
    stream = Stream(scen, 2)
    c0 = stream.start_cell
    assert stream.actions([START, START]).tolist() == [HOVER, HOVER]
    with pytest.raises(InputError, match=r"trajectory\[0\]"):
        stream.actions([list(c0), list(c0)])  # q0 is not c0: c0 is two moves away
    with pytest.raises(InputError, match=r"trajectory\[1\]"):
        stream.actions([None, [c0[0] + 3, c0[1]]])
    with pytest.raises(InputError, match="2 epochs"):
        stream.actions([None])
    a, b = _corner(scen)
    with pytest.raises(InputError, match="not one allowed move"):
        Stream(replace(scen, uav_start=scen.grid.centre(np.array(a))), 2).actions([None, list(b)])
    with pytest.raises(InputError, match="blocked"):
        stream.actions([None, [a[0] + 1, a[1]]])
