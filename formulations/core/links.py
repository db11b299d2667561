"""Link models (docs/model.md section 3, parameter ``link_model``) as small objects.

A link model turns the free-space gain and the range test into the gain and the offloading
permission every MD sees from one UAV position. ``formulations.core.model.links`` computes
the distances, the range test and (only for a model that asks, ``needs_los``) the exact
line-of-sight test, then calls ``apply``.

The certified bounds rely on two properties that every model must keep (tested in
``tests/test_links.py``):

1. the gain is non-increasing in the horizontal distance ``d`` (``free_space_gain`` is, and
   a model only ever scales it down or leaves it);
2. a model's gain never exceeds ``free_space_gain`` and it never allows offloading outside
   the range ``d <= R_comm``.

Together: the free-space gain at the smallest distance over a region or a slot interval,
with offloading allowed wherever it is in range, is an optimistic link for every model
(``formulations.mission.tdo`` interval bounds, ``formulations.paths.euclid``).

Adding a link model is one class here and one entry in ``LINK_MODELS``
(docs/architecture.md).
"""

from __future__ import annotations

import numpy as np

from formulations.core.errors import InputError


def free_space_gain(params, distance):
    """``g = beta0 / (h^2 + d^2)`` (docs/model.md section 3): non-increasing in ``d >= 0``."""
    return params.beta0 / (params.h**2 + distance**2)


class LinkModel:
    """Base of the link models: ``apply(gain, in_range, los, params) -> (gain, can_offload)``.

    ``gain`` is ``free_space_gain`` per MD, ``in_range`` whether ``d_j <= R_comm``, ``los``
    whether the segment UAV-MD crosses no blocked cell (all True unless ``needs_los``).
    The result must satisfy the module's two properties.
    """

    name: str = ""
    needs_los: bool = False

    def apply(self, gain, in_range, los, params):
        raise NotImplementedError


class Distance(LinkModel):
    """``distance`` (default): range only, the free-space gain unchanged."""

    name = "distance"

    def apply(self, gain, in_range, los, params):
        return gain, in_range


class Blocked(LinkModel):
    """``blocked``: no link when the segment crosses a blocked cell; the gain is unchanged."""

    name = "blocked"
    needs_los = True

    def apply(self, gain, in_range, los, params):
        return gain, in_range & los


class Nlos(LinkModel):
    """``nlos``: a crossing link is kept but loses ``nlos_loss_dB`` (>= 0) of gain."""

    name = "nlos"
    needs_los = True

    def apply(self, gain, in_range, los, params):
        return np.where(los, gain, gain * 10.0 ** (-params.nlos_loss_dB / 10.0)), in_range


#: The link models by name (the values ``params.link_model`` accepts).
LINK_MODELS: dict[str, LinkModel] = {m.name: m for m in (Distance(), Blocked(), Nlos())}


def link_model(name: str) -> LinkModel:
    """The link model called ``name`` (exit code 2 for an unknown one)."""
    try:
        return LINK_MODELS[name]
    except KeyError:
        raise InputError(f"params.link_model: unknown link model {name!r} (expected one of {', '.join(LINK_MODELS)})") from None
