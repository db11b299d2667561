"""The model: the ONLY place where uavfog computes costs (MODEL.md sections 3-6).

Every cost of the project comes from here: task delay and energy, the batch cost S(q),
constraint violations, and the trajectory value R. Everything is vectorized with numpy
over tasks and over a leading population axis of candidate decisions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# ---------------------------------------------------------------------------------------
# Trajectory value (MODEL.md section 6, paper eq. 3)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrajectoryValue:
    """``R = length + turn_cost`` of a polyline; lengths in cells (MODEL.md section 6)."""

    R: float
    length: float
    turns: int
    turn_cost: float


def turn_angles_deg(points) -> np.ndarray:
    """Angle in degrees between successive headings of a polyline (zero-length legs dropped)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    legs = np.diff(p, axis=0)
    legs = legs[np.hypot(legs[:, 0], legs[:, 1]) > 0]
    if len(legs) < 2:
        return np.zeros(0)
    h = np.arctan2(legs[:, 1], legs[:, 0])
    dh = np.abs(np.angle(np.exp(1j * np.diff(h))))
    return np.degrees(dh)


def trajectory_value(points, *, phi: float = 2.0, unit: float = 1.0) -> TrajectoryValue:
    """Paper eq. (3): ``R = sum_t d_u(t) + sum_z (theta_z / 180)^phi``.

    ``points`` is the polyline (grid cell centres or a grid-free path) in length units,
    ``unit`` the cell side in those units, so step lengths are counted in cells. A turn
    is a vertex where the heading changes (theta > 1e-9 degrees); collinear vertices cost
    nothing.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2) / unit
    length = float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0
    theta = turn_angles_deg(p)
    theta = theta[theta > 1e-9]
    turn_cost = float(np.sum((theta / 180.0) ** phi))
    return TrajectoryValue(R=length + turn_cost, length=length, turns=int(len(theta)), turn_cost=turn_cost)
