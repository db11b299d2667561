"""A toy planner for tests/test_registry_toy.py: a shortest octile path, scored by R.

What docs/architecture.md's "add a planner" asks for: one module with a settings dataclass
and ``plan``; it reuses the shared grid graph (``formulations.paths``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from formulations.core.scenario import RANGES
from formulations.core.settings import Settings, setting
from formulations.paths.exact import octile_path
from formulations.paths.graph import cell_centres, path_result, validate_endpoints


@dataclass(frozen=True, kw_only=True)
class ToyPlannerSettings(Settings):
    """``phi``: the turn exponent of R (docs/model.md section 6)."""

    phi: float = setting(2.0, RANGES["phi"])


def plan(grid, start, goal, *, settings: ToyPlannerSettings | None = None, rng=None):
    """A shortest 8-connected path (status ``feasible``: short, not R-optimal)."""
    settings = settings or ToyPlannerSettings()
    started = time.perf_counter()
    start, goal = validate_endpoints(grid, start, goal)
    cells = octile_path(grid, start, goal)
    return path_result(grid, cell_centres(grid, cells), planner="toy", status="feasible", phi=settings.phi, started=started)
