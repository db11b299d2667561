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

Link models are registered like methods (docs/architecture.md): the three built-ins here,
others by ``register_link_model(model)`` or through the entry-point group
``uavfog.link_models`` of an installed package, each entry point naming a ``LinkModel``
instance (or a ``LinkModel`` subclass, or an iterable of either), loaded the first time the
table is read::

    [project.entry-points."uavfog.link_models"]
    rician = "my_package.links:Rician"

``params.link_model`` accepts every registered name (``names()``).
"""

from __future__ import annotations

import numpy as np

from formulations.core.errors import InputError
from formulations.core.plugins import load_entry_points

ENTRY_POINT_GROUP = "uavfog.link_models"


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


#: The link models of this package (docs/model.md section 3), in the order the docs list them.
BUILTIN = ("distance", "blocked", "nlos")

_TABLE: dict[str, LinkModel] = {}
_ENTRY_POINTS_LOADED = False


def register_link_model(model, *, replace_existing: bool = False) -> LinkModel:
    """Add a link model (a ``LinkModel`` instance, or a subclass, instantiated) under its
    ``name``; InputError if it is not one, or its name is taken and ``replace_existing`` is
    False. It must keep the module's two properties (the certified bounds rely on them)."""
    if isinstance(model, type) and issubclass(model, LinkModel):
        model = model()
    if not isinstance(model, LinkModel) or not isinstance(model.name, str) or not model.name:
        raise InputError(f"link model: expected a LinkModel with a name, got {model!r}")
    known = _TABLE.get(model.name)
    if known is not None and not replace_existing and type(known) is not type(model):
        raise InputError(f"link model {model.name!r} is already registered ({type(known).__module__})")
    _TABLE[model.name] = model
    return model


def unregister_link_model(name: str) -> None:
    """Remove a link model (tests that register one clean up with this)."""
    _TABLE.pop(name, None)


def names() -> tuple[str, ...]:
    """Every registered link model's name: the built-ins first, then plug-ins."""
    _load_entry_points()
    return tuple(_TABLE)


def link_model(name: str) -> LinkModel:
    """The link model called ``name`` (exit code 2 for an unknown one)."""
    _load_entry_points()
    try:
        return _TABLE[name]
    except KeyError:
        raise InputError(f"params.link_model: unknown link model {name!r} (expected one of {', '.join(_TABLE)})") from None


def _load_entry_points() -> None:
    """Register what installed packages declare in ``uavfog.link_models`` (once): a model
    or a list/tuple of them. A broken entry point is one ``PluginWarning`` naming it
    (``formulations.core.plugins``); only a scenario using it then fails."""
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True

    def take(ep) -> None:
        obj = ep.load()
        for model in obj if isinstance(obj, (list, tuple)) else (obj,):
            register_link_model(model, replace_existing=True)

    load_entry_points(ENTRY_POINT_GROUP, take)


for _builtin in (Distance, Blocked, Nlos):
    register_link_model(_builtin)
