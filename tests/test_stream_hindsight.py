"""The certified hindsight optimum of a stream (formulations.stream.hindsight) against an
exhaustive dynamic programme over every (epoch, position) node, written here from the
model's rules alone: its own move rules and reachability, every node solved by the
method, the model's flight energy of an epoch."""

import math
from dataclasses import replace

import numpy as np
import pytest

from compare.testing import make_scenario
from formulations.core import flight
from formulations.core.deadline import Deadline
from formulations.core.grid import grid_from_cells
from formulations.core.result import OPTIMALITY_TOLERANCE, within_tolerance
from formulations.core.termination import Termination
from formulations.mission.global_stop import slots_for_length
from formulations.mission.search import certified_objective
from formulations.mission.tdo import slot_solver
from formulations.stream import hindsight
from formulations.stream.model import Stream
from formulations.stream.nodes import Nodes

MOVES = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if (dx, dy) != (0, 0)]


def _free(grid, x, y):
    return 0 <= x < grid.width and 0 <= y < grid.height and not grid.blocked[x, y]


def _move_ok(grid, x, y, dx, dy):
    """docs/model.md section 6: into a free cell; a diagonal needs both side cells free."""
    return _free(grid, x + dx, y + dy) and (dx == 0 or dy == 0 or (_free(grid, x + dx, y) and _free(grid, x, y + dy)))


def exhaustive(scen, epochs, assign, seed=0, settings=None):
    """``min J`` over every trajectory: every node solved, a layered DP over positions
    ``None`` (the start q0) and free cells, costs summed in epoch order."""
    p, grid = scen.params, scen.grid
    stream = Stream(scen, epochs)  # its batches and epoch length only
    epoch_s = stream.epoch_s
    c0 = tuple(int(v) for v in grid.cell_of(scen.uav_start))
    lead = float(np.hypot(*(scen.uav_start - grid.centre(np.array(c0)))))

    def flight_of(length):
        return float(flight.epoch_flight(p, slots_for_length(length, p.v_max, p.L), epoch_s))

    def node_cost(e, pos):
        batch = stream.batch(e)
        q = scen.uav_start if pos is None else grid.centre(np.array(pos))
        return float(certified_objective(batch, slot_solver(assign, batch, settings=settings, seed=seed)(q), q))

    best = {None: 0.0}
    for e in range(epochs):
        nxt = {}
        for pos, value in best.items():
            x, y = c0 if pos is None else pos
            steps = [(pos, 0.0)] + [((x + dx, y + dy), (lead if pos is None else 0.0) + grid.cell * math.hypot(dx, dy))
                                     for dx, dy in MOVES if _move_ok(grid, x, y, dx, dy)]
            for to, length in steps:
                cost = value + (node_cost(e, to) + flight_of(length))
                nxt[to] = min(nxt.get(to, math.inf), cost)
        best = nxt
    return min(best.values())


CHEAP = hindsight.HindsightSettings(bounds=("cheap",))
CASES = [  # (seed, flight model, epochs, method, settings): the cheap bound alone keeps them fast
    (1, "paper", 3, "ran", CHEAP), (2, "rotary", 3, "ran", CHEAP), (3, "paper", 4, "ca", CHEAP),
    (4, "rotary", 3, "ca", None), (10, "paper", 5, "ran", CHEAP), (11, "rotary", 5, "ran", CHEAP),
]


@pytest.mark.parametrize("seed, model, epochs, assign, settings", CASES)
def test_hindsight_equals_the_exhaustive_dynamic_programme(seed, model, epochs, assign, settings):
    scen = make_scenario("small", seed, G=7, N_o_min=6, N_o_max=6, flight_model=model)
    stream = Stream(scen, epochs)
    result = hindsight.solve(stream, Nodes(stream, assign, seed=0), settings=settings)
    J = exhaustive(scen, epochs, assign)
    assert result.J == J and result.exact
    assert result.lower_bound <= result.J and result.n_solved <= result.n_reachable
    assert result.J == pytest.approx(float(np.sum(result.cost)), rel=1e-12)
    assert result.status == ("optimal" if within_tolerance(result.J, result.lower_bound) else "feasible")


@pytest.mark.slow
@pytest.mark.parametrize("seed, model, epochs", [(5, "paper", 2), (5, "rotary", 3), (6, "paper", 3), (7, "rotary", 3)])
def test_certified_hindsight_equals_the_exhaustive_dynamic_programme(seed, model, epochs):
    scen = make_scenario("small", seed, G=4, N_o_min=2, N_o_max=2, flight_model=model)
    stream = Stream(scen, epochs)
    result = hindsight.solve(stream, Nodes(stream, "best", seed=0))
    J = exhaustive(scen, epochs, "best")
    assert result.J == J and result.status == "optimal"
    assert result.lower_bound <= J <= result.lower_bound * (1 + OPTIMALITY_TOLERANCE)


@pytest.mark.slow
def test_the_search_is_the_same_for_any_number_of_workers():
    scen = make_scenario("small", 8, G=6, N_o_min=4, N_o_max=4, flight_model="rotary")
    stream = Stream(scen, 4)
    one = hindsight.solve(stream, Nodes(stream, "ca", seed=3))
    two = hindsight.solve(stream, Nodes(stream, "ca", seed=3, jobs=2))
    assert (one.J, one.lower_bound, one.n_solved) == (two.J, two.lower_bound, two.n_solved)
    assert np.array_equal(one.cells, two.cells)


def test_a_search_cut_by_its_time_limit_keeps_a_valid_lower_bound():
    scen = make_scenario("small", 9, G=8, N_o_min=6, N_o_max=6)
    stream = Stream(scen, 6)
    full = hindsight.solve(stream, Nodes(stream, "ca", seed=0))
    cut = hindsight.solve(stream, Nodes(stream, "ca", seed=0), settings=hindsight.HindsightSettings(termination=Termination(time_limit=1e-3)))
    assert cut.status == "time_limit" and not cut.exact
    assert cut.lower_bound <= full.J and (cut.J is None or cut.J >= full.J)


def test_a_walled_in_start_stays():
    """No move out of the start cell: the only trajectory hovers at q0."""
    scen = make_scenario("small", 2, G=7, N_o_min=0, N_o_max=0)
    cx, cy = (int(v) for v in scen.grid.cell_of(scen.uav_start))
    walls = [(cx + dx, cy + dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)
             if (dx, dy) != (0, 0) and 0 <= cx + dx < 7 and 0 <= cy + dy < 7]
    scen = replace(scen, grid=grid_from_cells(7, 7, np.array(walls), scen.grid.cell))
    stream = Stream(scen, 3)
    result = hindsight.solve(stream, Nodes(stream, "ran", seed=0), settings=CHEAP)
    assert result.n_reachable == 3 and result.cells[:, 0].tolist() == [[-1, -1]] * 3
    assert result.J == exhaustive(scen, 3, "ran")


class Closing(Deadline):
    """A deadline that leaves almost no time (``remaining``) and passes only when told."""

    def __init__(self):
        super().__init__(1e-6)
        self.passed = False

    def expired(self):
        return self.passed

    def remaining(self):
        return 1e-6


class PassingAfterASolve(Nodes):
    """Nodes whose first batch of solves ends with the deadline passed."""

    def values(self, nodes):
        out = super().values(nodes)
        self.deadline.passed = True
        return out


def test_a_search_about_to_be_cut_solves_its_optimistic_path_for_an_answer():
    scen = make_scenario("small", 9, G=8, N_o_min=6, N_o_max=6)
    stream = Stream(scen, 6)
    full = hindsight.solve(stream, Nodes(stream, "ran", seed=0), settings=CHEAP)
    closing = Closing()
    cut = hindsight.solve(stream, PassingAfterASolve(stream, "ran", seed=0, deadline=closing), settings=CHEAP,
                          deadline=closing)
    assert cut.status == "time_limit" and cut.J is not None and not cut.exact
    assert cut.lower_bound <= full.J <= cut.J and cut.n_solved <= stream.epochs + 1


def test_after_the_forced_solves_the_search_goes_on_while_time_is_left():
    """The optimistic path solved at once for an answer, the rounds continue: a deadline that
    never passes gives the exact optimum."""
    scen = make_scenario("small", 9, G=8, N_o_min=6, N_o_max=6)
    stream = Stream(scen, 6)
    full = hindsight.solve(stream, Nodes(stream, "ran", seed=0), settings=CHEAP)
    late = hindsight.solve(stream, Nodes(stream, "ran", seed=0), settings=CHEAP, deadline=Closing())
    assert late.exact and late.J == full.J and late.status == full.status


def test_a_deadline_passed_in_the_set_up_answers_a_valid_bound_at_once():
    """Cut before every epoch was bounded: no trajectory, a lower bound with 0 for the epochs
    not reached (S >= 0), below the optimum."""
    scen = make_scenario("small", 9, G=8, N_o_min=6, N_o_max=6)
    stream = Stream(scen, 6)
    full = hindsight.solve(stream, Nodes(stream, "ran", seed=0), settings=CHEAP)
    gone = Deadline(1e-9)
    cut = hindsight.solve(stream, Nodes(stream, "ran", seed=0, deadline=gone), settings=CHEAP, deadline=gone)
    assert cut.status == "time_limit" and cut.J is None and cut.n_solved == 0
    assert 0 <= cut.lower_bound <= full.J
