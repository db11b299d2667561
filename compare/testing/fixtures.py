"""pytest fixtures for your own method's tests (docs/plugins.md); needs pytest.

Import them into a test module or your ``conftest.py``::

    from compare.testing.fixtures import *   # link_model, scenario_factory, small_scenario, paper_scenario

They are not a ``pytest11`` plug-in on purpose: an installed plug-in loads in every pytest
session of the environment; these load only where you import them.
"""

from __future__ import annotations

import pytest

from compare.testing import LINK_MODELS, make_scenario

__all__ = ["link_model", "scenario_factory", "small_scenario", "paper_scenario", "SMALL_SEEDS", "PAPER_SEEDS"]

#: Seeds of the parametrized scenario fixtures.
SMALL_SEEDS = (0, 1, 2)
PAPER_SEEDS = (0, 1)


@pytest.fixture(params=LINK_MODELS)
def link_model(request) -> str:
    """Each link model of docs/model.md section 3: ``distance``, ``blocked``, ``nlos``."""
    return request.param


@pytest.fixture
def scenario_factory():
    """``make_scenario(preset="small", seed=0, *, link_model="distance", **overrides)``."""
    return make_scenario


@pytest.fixture(params=SMALL_SEEDS, ids=lambda s: f"small-seed{s}")
def small_scenario(request, link_model):
    """A ``small`` scenario (3 MDs, a few tasks) for every seed of ``SMALL_SEEDS`` and link model."""
    return make_scenario("small", request.param, link_model=link_model)


@pytest.fixture(params=PAPER_SEEDS, ids=lambda s: f"paper-seed{s}")
def paper_scenario(request, link_model):
    """A ``paper`` scenario (50 MDs, about 35 tasks) for every seed of ``PAPER_SEEDS`` and link model."""
    return make_scenario("paper", request.param, link_model=link_model)
