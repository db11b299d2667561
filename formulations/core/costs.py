"""The cost table of docs/model.md sections 3-4, written once over an array namespace.

Every function here is plain arithmetic on its arguments plus ``xp.log1p``, so the same
expressions evaluate numbers (``xp = numpy``: ``formulations.core.model`` over tasks and a
population axis) and build symbolic expressions (``xp`` a CasADi shim:
``formulations.assignment.nlp``). ``tests/test_costs.py`` checks the two against each other.

Domain: the functions assume the chosen site's variables are in use (``C > 0``, positive
frequencies); ``formulations.core.model`` masks the unused entries. Changing a formula here
changes it for the model, the NLP and every method at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def shannon_rate(channels, power, gain, params, xp=np):
    """``r(C, p) = C B log2(1 + p g / (C B N0))`` (docs/model.md section 3), for ``C > 0``.

    Increasing in C and in p, and in the gain g.
    """
    bw = channels * params.B
    return bw * (xp.log1p(power * gain / (bw * params.N0)) / np.log(2.0))  # log1p: no underflow to 0 at tiny SNR


def shannon_rate_slope(channels, power, gain, params):
    """``dr/dp = C B a / ((1 + a p) ln 2)``, ``a = g / (C B N0)``: positive, decreasing in p."""
    a = gain / (channels * params.B * params.N0)
    return channels * params.B * a / ((1.0 + a * power) * np.log(2.0))


def compute(c, f, kappa):
    """Running ``c`` cycles at frequency ``f``: ``D = c / f``, ``E = kappa c f^2`` -> ``(delay, energy)``."""
    return c / f, kappa * c * f**2


def compute_slope(c, f, kappa, eps):
    """``d/df (c/f + eps kappa c f^2)`` as its ``(increasing, decreasing)`` parts
    ``(2 eps kappa c f, c / f^2)``; the cost is convex in f > 0."""
    return 2.0 * eps * kappa * c * f, c / f**2


@dataclass(frozen=True, eq=False)
class Radio:
    """Airtime and radio energy of an offloaded task (docs/model.md section 4).

    ``up = s / r``, ``down = o / r^dl`` (seconds), ``energy = p_j up + p^U down`` (J).
    """

    up: object
    down: object
    energy: object


def radio(s, o, up_rate, down_rate, p_md, p_uav) -> Radio:
    """The transmission terms shared by the UAV and DC rows of the table."""
    up = s / up_rate
    down = o / down_rate
    return Radio(up=up, down=down, energy=p_md * up + p_uav * down)


#: The radio terms of a task that does not transmit (the fixed part of a row).
NO_RADIO = Radio(up=0.0, down=0.0, energy=0.0)


def md_cost(c, f_md, params):
    """MD row: ``D = c / f_j``, ``E = kappa_M c f_j^2`` -> ``(delay, energy)``."""
    return compute(c, f_md, params.kappa_md)


def uav_cost(c, link: Radio, f_uav, params):
    """UAV row: ``D = s/r + c/f^U + o/r^dl``, ``E = p_j s/r + kappa_U c (f^U)^2 + p^U o/r^dl``."""
    delay, energy = compute(c, f_uav, params.kappa_uav)
    return link.up + delay + link.down, link.energy + energy


def dc_cost(s, o, c, link: Radio, params):
    """DC row: ``D = s/r + s/R_b + c/f_DC + o/R_b + o/r^dl``, ``E = p_j s/r + P_b s/R_b + p^U o/r^dl``.

    The DC's own energy is not counted (docs/model.md section 4, Choice).
    """
    return link.up + (s + o) / params.R_b + c / params.f_dc + link.down, link.energy + params.P_b * s / params.R_b


def weighted(delay_energy, eps):
    """The task's cost ``D + eps E`` of one row (docs/model.md section 4)."""
    delay, energy = delay_energy
    return delay + eps * energy
