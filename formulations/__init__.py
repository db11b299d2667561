"""The problem itself: the core (model, scenarios, grids, feasibility), the registry of
methods, and our exact/convex solvers (assignment, paths, mission)."""

from formulations.core.cache import use_user_numba_cache

use_user_numba_cache()  # before any module of ours compiles a numba kernel (formulations.core.cache)
