"""Flight energy of the mission (docs/model.md section 7), parameter ``flight_model``.

- ``paper``: ``E_u = 0.5 M L v^2`` per slot (the paper's expression after its eq. 5), ``M``
  the effective mass of the presets (break-even calibration, docs/model.md section 7).
- ``rotary``: ``E_u = P(v) L``, the rotary-wing propulsion power of Zeng, Xu and Zhang
  (IEEE TWC 2019, eq. 12):

      P(V) = P0 (1 + 3 V^2 / U_tip^2)
           + P_i ( sqrt(1 + V^4 / (4 v0^4)) - V^2 / (2 v0^2) )^(1/2)
           + 0.5 d0 rho s A V^3

  (blade profile, induced and parasite power), every constant a parameter: ``P0``,
  ``P_i``, ``U_tip``, ``v0_hover``, ``d0``, ``rho_air``, ``rotor_solidity``, ``rotor_area``.

The UAV always flies at ``v_max`` (docs/model.md section 6), so ``E_u`` is one number per
scenario, and the mission's flight term of ``t`` slots is ``eps t E_u``; the mission cost of
stopping at slot t is ``L(t) = S + eps t E_u`` (``mission_cost``). A stream's epoch
(docs/model.md section 11) flies ``T`` slots and hovers for the rest of its ``epoch_s``
seconds (``epoch_energy``): hovering is free under ``paper`` (as in a mission) and costs
``P(0)`` under ``rotary``. These are the only definitions of the flight energy; the stop
searches, the global stop point and the streams use them.
"""

from __future__ import annotations

import numpy as np

from formulations.core.model import FLIGHT_MODELS, Params


def propulsion_power(params: Params, V):
    """``P(V)`` in W of the rotary-wing model (module doc), vectorized over ``V`` (m/s).

    The induced term uses ``sqrt(1 + x^2) - x = 1 / (sqrt(1 + x^2) + x)``,
    ``x = V^2 / (2 v0^2)``, which is free of cancellation at high speed.
    """
    p = params
    V = np.asarray(V, dtype=float)
    with np.errstate(over="ignore", divide="ignore"):  # extreme U_tip, v0_hover: inf terms, never NaN
        x = V**2 / (2.0 * p.v0_hover**2)
        blade = p.P0 * (1.0 + 3.0 * (V / p.U_tip) ** 2) if p.P0 > 0 else np.zeros_like(V)  # P0 = 0: no 0 * inf
        induced = p.P_i * np.sqrt(1.0 / (np.sqrt(1.0 + x**2) + x))
    parasite = 0.5 * p.d0 * p.rho_air * p.rotor_solidity * p.rotor_area * V**3
    out = blade + induced + parasite
    return float(out) if out.ndim == 0 else out


def slot_energy(params: Params) -> float:
    """``E_u``: energy (J) of one flying slot at ``v_max`` under ``params.flight_model``."""
    p = params
    if p.flight_model == "paper":
        return 0.5 * p.M * p.L * p.v_max**2
    if p.flight_model == "rotary":
        return propulsion_power(p, p.v_max) * p.L
    raise ValueError(f"flight_model must be one of {FLIGHT_MODELS}, got {p.flight_model!r}")


def flight_energy(params: Params, t):
    """The weighted flight term of ``t`` flying slots, ``eps t E_u`` (s-equivalent, like S):
    0 where ``eps t = 0`` (no flight, or no energy weight) even when ``E_u`` is inf (the
    rotary model at an extreme ``U_tip``), never ``0 * inf``; scalar for a scalar ``t``."""
    w = params.eps * np.asarray(t, dtype=float)
    with np.errstate(invalid="ignore"):
        out = np.where(w == 0, 0.0, w * slot_energy(params))
    return float(out) if out.ndim == 0 else out


def mission_cost(params: Params, S, t):
    """``L(t) = S + eps t E_u``: stopping at slot t with batch cost S there (docs/model.md section 7)."""
    return S + flight_energy(params, t)


def epoch_energy(params: Params, slots, epoch_s: float):
    """Energy (J) of one epoch of a stream that flies ``slots`` slots at ``v_max`` and hovers
    for the rest of its ``epoch_s`` seconds (docs/model.md section 11): ``slots E_u`` under
    ``paper`` (hovering is free, as in a mission); ``P(v_max) L slots + P(0) max(epoch_s -
    L slots, 0)`` under ``rotary`` (a first move out of the start that overruns the epoch
    hovers for none of it). Vectorized over ``slots``."""
    p = params
    t = np.asarray(slots, dtype=float)
    flying = np.where(t == 0, 0.0, t * slot_energy(p))
    if p.flight_model == "rotary":
        flying = flying + propulsion_power(p, 0.0) * np.maximum(epoch_s - p.L * t, 0.0)
    return float(flying) if flying.ndim == 0 else flying


def epoch_flight(params: Params, slots, epoch_s: float):
    """The weighted flight term of an epoch, ``eps E_fly`` (``epoch_energy``): 0 where ``eps = 0``
    or the epoch uses no energy, never ``0 * inf``; scalar for a scalar ``slots``."""
    energy = np.asarray(epoch_energy(params, slots, epoch_s), dtype=float)
    with np.errstate(invalid="ignore"):
        out = np.where((params.eps == 0) | (energy == 0), 0.0, params.eps * energy)
    return float(out) if out.ndim == 0 else out
