"""The online policies of a stream (formulations.stream.policies): what each one does, that
none sees a later batch, and that none beats the certified hindsight optimum."""

import numpy as np
import pytest

from compare.testing import make_scenario
from formulations.mission.search import certified_objective
from formulations.mission.tdo import slot_solver
from formulations.paths.exact import octile_distances
from formulations.core.deadline import Deadline
from formulations.core.scenario import target_md
from formulations.stream import hindsight, policies
from formulations.stream.model import START, Stream
from formulations.stream.nodes import Nodes

CHEAP = hindsight.HindsightSettings(bounds=("cheap",))


def _stream(seed, model, epochs=4, **overrides):
    return Stream(make_scenario("small", seed, G=7, N_o_min=6, N_o_max=6, flight_model=model, **overrides), epochs)


class Peeking(Stream):
    """A stream that refuses to give a batch later than the epoch being decided."""

    now = 0

    def batch(self, epoch):
        assert epoch <= self.now, f"a policy looked at epoch {epoch} while deciding epoch {self.now}"
        return super().batch(epoch)


@pytest.mark.parametrize("name", policies.POLICIES)
def test_no_policy_sees_a_later_batch_or_beats_the_hindsight_optimum(name):
    scen = make_scenario("small", 3, G=7, N_o_min=6, N_o_max=6, flight_model="rotary")
    stream = Peeking(scen, 4)

    def advance(epoch):
        stream.now = epoch + 1

    nodes = Nodes(stream, "ca", seed=0)
    result = policies.run(stream, nodes, policies.make_policy(name), callback=advance)
    stream.now = stream.epochs
    best = hindsight.solve(stream, nodes, settings=CHEAP)
    assert best.lower_bound <= best.J <= result.J
    assert result.regret(best)["regret"] >= 0 and result.regret(best)["certified_regret"] >= result.regret(best)["regret"]


def test_patrol_stays_under_paper_and_flies_back_and_forth_under_rotary_for_less_than_hovering():
    paper = _stream(1, "paper")
    nodes = Nodes(paper, "ran", seed=0)
    assert policies.run(paper, nodes, policies.make_policy("patrol")).cells[:, 0].tolist() == [list(START)] * 4
    rotary = _stream(1, "rotary", epochs=6)
    nodes = Nodes(rotary, "ran", seed=0)
    patrol = policies.run(rotary, nodes, policies.make_policy("patrol"))
    stay = policies.run(rotary, nodes, policies.make_policy("stay"))
    cells = patrol.cells[:, 0].tolist()
    assert cells[1:] == [cells[1], cells[2]] * 2 + [cells[1]] and cells[1] != cells[2]
    assert np.all(patrol.flight[1:] < rotary.hover_flight) and patrol.flight.sum() < stay.flight.sum()


def test_busiest_steps_toward_the_current_batchs_busiest_md():
    stream = _stream(2, "paper", epochs=5)
    result = policies.run(stream, Nodes(stream, "ran", seed=0), policies.make_policy("busiest"))
    here = stream.start_cell
    for e, cell in enumerate(map(tuple, result.cells[:, 0].tolist())):
        batch = stream.batch(e)
        there = here if cell == START else cell
        if batch.n_tasks == 0:
            assert there == here
            continue
        goal = tuple(int(v) for v in batch.grid.cell_of(batch.mds[target_md(batch)]))
        dist = octile_distances(batch.grid, [goal])[0]
        assert dist[there] < dist[here] or here == goal == there
        here = there


def test_greedy_takes_the_cheapest_next_position_for_the_current_batch():
    stream = _stream(4, "rotary", epochs=3)
    result = policies.run(stream, Nodes(stream, "ca", seed=0), policies.make_policy("greedy"))
    cell = START
    for e, nxt in enumerate(map(tuple, result.cells[:, 0].tolist())):
        batch = stream.batch(e)
        solve = slot_solver("ca", batch, seed=0)
        options = {}
        for a in np.flatnonzero(stream.allowed(cell)):
            to = stream.next_cell(cell, int(a))
            q = stream.position(to)
            options[to] = float(certified_objective(batch, solve(q), q)) + stream.flight(cell, int(a))
        assert options[nxt] == min(options.values())
        cell = nxt


def test_receding_with_a_horizon_of_one_epoch_is_greedy():
    stream = _stream(5, "rotary", epochs=4)
    nodes = Nodes(stream, "ca", seed=0)
    greedy = policies.run(stream, nodes, policies.make_policy("greedy"))
    receding = policies.run(stream, nodes, policies.make_policy("receding", policies.RecedingSettings(horizon=1)))
    assert np.array_equal(greedy.cells, receding.cells) and greedy.J == receding.J


def test_an_unknown_policy_or_a_setting_of_one_without_settings_is_refused():
    with pytest.raises(policies.InputError, match="unknown policy"):
        policies.make_policy("teleport")
    with pytest.raises(policies.InputError, match="takes no settings"):
        policies.make_policy("stay", policies.RecedingSettings())
    with pytest.raises(policies.InputError, match="horizon"):
        policies.RecedingSettings(horizon=0)


def test_a_policy_cut_by_its_deadline_reports_the_trajectory_so_far_without_J():
    stream = _stream(6, "paper", epochs=3)
    result = policies.run(stream, Nodes(stream, "ran", seed=0), policies.make_policy("greedy"), deadline=Deadline(0.0))
    assert result.status == "time_limit" and result.J is None
    assert result.cells[:, 0].tolist() == [list(START)] * 3 and all(s is None for s in result.statuses)
