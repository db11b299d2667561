"""The properties every link model must keep, for every registered link model
(formulations/core/links.py): the certified bounds use the free-space gain at the smallest
distance as an optimistic link."""

from dataclasses import replace
from functools import lru_cache

import numpy as np
from hypothesis import given, settings, strategies as st

from formulations.core.links import free_space_gain, link_model
from formulations.core.links import names as link_model_names
from formulations.core.model import Params, link_table, links
from compare.testing import make_scenario


@lru_cache(maxsize=None)
def scenario(seed: int, link_model: str):
    base = make_scenario("small", seed)
    return replace(base, params=base.params.with_(link_model=link_model))


@settings(max_examples=200, deadline=None)
@given(d1=st.floats(0.0, 1e5), d2=st.floats(0.0, 1e5), h=st.floats(1.0, 500.0))
def test_free_space_gain_is_non_increasing_in_distance(d1, d2, h):
    params = Params(h=h)
    near, far = min(d1, d2), max(d1, d2)
    assert free_space_gain(params, near) >= free_space_gain(params, far)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 3), model=st.sampled_from(sorted(link_model_names())),
       q1=st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)), q2=st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)))
def test_free_space_gain_at_the_smaller_distance_bounds_every_model(seed, model, q1, q2):
    scen = scenario(seed, model)
    p = scen.params
    at1, at2 = links(scen, np.array(q1) * p.S), links(scen, np.array(q2) * p.S)
    for link in (at1, at2):
        assert np.all(link.gain <= free_space_gain(p, link.distance))
        assert not np.any(link.can_offload & (link.distance > p.R_comm * (1 + 1e-9)))
    optimistic = free_space_gain(p, np.minimum(at1.distance, at2.distance))
    assert np.all(optimistic >= at1.gain) and np.all(optimistic >= at2.gain)


def test_obstacle_models_differ_from_distance_somewhere():
    """The property test is not vacuous: the obstacle-aware models do cut links."""
    seen = {m: False for m in link_model_names() if link_model(m).needs_los}
    for seed in range(4):
        for model in seen:
            scen = scenario(seed, model)
            for q in scen.mds:
                link = links(scen, q)
                free = free_space_gain(scen.params, link.distance)
                seen[model] |= bool(np.any(link.gain < free) or np.any(~link.can_offload & (link.distance <= scen.params.R_comm)))
    assert all(seen.values()), seen


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 3), model=st.sampled_from(sorted(link_model_names())), n=st.integers(1, 40),
       chunk=st.integers(1, 300))
def test_link_table_rows_are_the_links_at_each_position(seed, model, n, chunk):
    """``link_table`` at T positions, its line-of-sight tests cut into chunks of any size,
    gives row by row what ``links`` gives at one position."""
    import formulations.core.model as model_module

    scen = scenario(seed, model)
    qs = np.random.default_rng(seed * 1000 + n).random((n, 2)) * scen.params.S
    saved = model_module.LOS_CHUNK
    model_module.LOS_CHUNK = chunk
    try:
        table = link_table(scen, qs)
    finally:
        model_module.LOS_CHUNK = saved
    for t, q in enumerate(qs):
        one = links(scen, q)
        for got, want in zip(table, (one.distance, one.gain, one.can_offload, one.los)):
            assert np.array_equal(got[t], want)
