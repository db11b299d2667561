"""The rules every uavfog environment follows (docs/envs.md "Rules of every environment"):
one base class, ``UavfogEnv``, so a new environment (``Horizon-v0``, a fleet) inherits them.

- **Actions**: ``step`` takes only an element of ``action_space`` (``checked_action``):
  the right type, shape, integer dtype and range; anything else raises ``InputError`` (a
  ``ValueError``) naming the space, as Gymnasium's own environments refuse an action
  outside their space. No action is clipped, wrapped or reinterpreted.
- **Masks**: ``action_masks()`` is the flat boolean mask sb3-contrib's ``MaskablePPO``
  reads (``n`` entries for ``Discrete(n)``, ``sum(nvec)`` for ``MultiDiscrete(nvec)``,
  the per-dimension masks concatenated), from the environment's ``action_mask()``; reach
  it through Gymnasium's wrappers with ``env.get_wrapper_attr("action_masks")``.
- **Serving methods**: a method that serves a batch must return a decision; a method
  declaring ``bound_only`` (``formulations.registry``) is refused at construction with one
  line (``serving_method``, ``formulations.mission.request``'s, which the stream requests
  also use), as a mission refuses it.
- **Options**: a bad ``render_mode`` or count is an ``InputError`` (``check_render_mode``,
  ``checked_count``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from formulations.core.errors import InputError
from formulations.mission.request import serving_method  # noqa: F401  (the rule's one implementation)
from heuristics import methods as _paper_methods  # noqa: F401  (registers the paper's methods)


def checked_action(space: spaces.Space, action):
    """``action`` as an element of ``space`` (``Discrete``: an int; ``MultiDiscrete``: an
    int64 array of its shape), or ``InputError`` when it is not one: a bool, a float, a
    wrong shape or an entry out of range."""
    if isinstance(space, spaces.Discrete):
        ok = isinstance(action, (int, np.integer)) and not isinstance(action, (bool, np.bool_))
        ok = ok or (isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer))
        if ok and space.contains(action):
            return int(action)
    elif isinstance(space, spaces.MultiDiscrete):
        arr = np.asarray(action) if isinstance(action, (list, tuple, np.ndarray)) else None
        if arr is not None and np.issubdtype(arr.dtype, np.integer) and space.contains(arr):
            return arr.astype(np.int64)
    else:
        raise TypeError(f"checked_action: no rule for {space}")
    raise InputError(f"action: {_shown(action)} is not in the action space {space}")


def _shown(action) -> str:
    """A short description of an action for an error message (its value, type, dtype and shape)."""
    if isinstance(action, np.ndarray):
        text = np.array2string(action, threshold=8)
        return f"{text} (array of dtype {action.dtype}, shape {action.shape})"
    return f"{action!r} ({type(action).__name__})"


def checked_count(name: str, value, lo: int) -> int:
    """``value`` as an int of at least ``lo``; ``InputError`` naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise InputError(f"{name}: must be an integer >= {lo}, got {value!r}")
    return int(value)


def check_render_mode(render_mode, modes) -> None:
    if render_mode is not None and render_mode not in modes:
        raise InputError(f"render_mode: must be None or one of {list(modes)}, got {render_mode!r}")


class UavfogEnv(gym.Env):
    """The base of the uavfog environments (module doc): ``action_masks()`` from the
    subclass's ``action_mask()``, and ``checked_action`` for ``step``."""

    def action_mask(self) -> np.ndarray:
        """The allowed actions in the space's own layout (one row per dimension)."""
        raise NotImplementedError

    def action_masks(self) -> np.ndarray:
        """(n,) or (sum(nvec),) bool: ``action_mask()`` flattened, as sb3-contrib reads it."""
        return np.asarray(self.action_mask(), dtype=bool).reshape(-1)

    def checked(self, action):
        return checked_action(self.action_space, action)
