"""Trajectory planning on the grid (docs/model.md section 6): the shared grid graph and
path results (``graph``), the exact planner (``exact``) and the Euclidean bound (``euclid``).

``from formulations.paths import PathResult, ...`` keeps working: the names of ``graph``
are re-exported here.
"""

from formulations.paths.graph import *  # noqa: F401,F403

