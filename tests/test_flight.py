"""Flight energy (formulations.core.flight, docs/model.md section 7): the rotary-wing model
against its published constants computed independently here, and the paper's E_u."""

import math

import numpy as np
import pytest

from formulations.core import flight
from formulations.core.model import Params


def _zeng_xu_zhang(V, P0=79.86, Pi=88.63, U=120.0, v0=4.03, d0=0.6, rho=1.225, s=0.05, A=0.503):
    """Zeng, Xu, Zhang (IEEE TWC 2019) eq. (12), written out literally."""
    return (P0 * (1 + 3 * V**2 / U**2) + Pi * math.sqrt(math.sqrt(1 + V**4 / (4 * v0**4)) - V**2 / (2 * v0**2))
            + 0.5 * d0 * rho * s * A * V**3)


def test_rotary_power_matches_the_published_formula_and_numbers():
    p = Params()
    for V in (0.0, 1.0, 4.03, 10.0, 18.0, 30.0):
        assert flight.propulsion_power(p, V) == pytest.approx(_zeng_xu_zhang(V), rel=1e-12)
    assert round(flight.propulsion_power(p, 10.0), 1) == 126.0
    assert flight.propulsion_power(p, 0.0) == pytest.approx(79.86 + 88.63, rel=1e-15)  # hover P0 + P_i


def test_rotary_power_shape():
    p = Params()
    V = np.linspace(0.0, 40.0, 401)
    P = flight.propulsion_power(p, V)
    k = int(np.argmin(P))
    assert 0 < V[k] < 40  # the minimum-power speed lies between hover and high speed
    assert np.all(np.diff(P[:k + 1]) < 0) and np.all(np.diff(P[k:]) > 0)
    # each constant raises the power where its term acts
    assert flight.propulsion_power(p.with_(d0=1.2), 20.0) > flight.propulsion_power(p, 20.0)
    assert flight.propulsion_power(p.with_(P_i=100.0), 0.0) > flight.propulsion_power(p, 0.0)


def test_slot_energy_by_model():
    p = Params(M=0.3, L=0.1, v_max=10.0)
    assert flight.slot_energy(p) == 0.5 * 0.3 * 0.1 * 100.0
    rot = p.with_(flight_model="rotary")
    assert flight.slot_energy(rot) == pytest.approx(_zeng_xu_zhang(10.0) * 0.1, rel=1e-12)
    # the paper's E_u grows with M and v; both models' flight term is linear in t
    assert flight.slot_energy(p.with_(M=0.6)) > flight.slot_energy(p)
    assert flight.slot_energy(p.with_(v_max=12.0)) > flight.slot_energy(p)
    for q in (p, rot):
        assert flight.flight_energy(q, 7) == pytest.approx(7 * q.eps * flight.slot_energy(q), rel=1e-15)
        assert flight.mission_cost(q, 2.0, 7) == 2.0 + flight.flight_energy(q, 7)
    with pytest.raises(ValueError):
        flight.slot_energy(p.with_(flight_model="jet"))


def _calibrate_mass():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "calibrate_mass.py"
    spec = importlib.util.spec_from_file_location("calibrate_mass", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_calibrate_mass_prices_flight_with_the_flight_module(monkeypatch):
    """scripts/calibrate_mass.py has no flight energy of its own: with the one definition
    (``flight.slot_energy``) replaced, the per-kg unit it calibrates against follows it."""
    script = _calibrate_mass()
    with monkeypatch.context() as patch:
        patch.setattr(flight, "slot_energy", lambda params: 3.0 * params.M)
        row = script.gain_and_unit(1, "small")
    assert row["u"] == pytest.approx(row["eps"] * row["T_end"] * 3.0, rel=1e-12)
    p = Params(eps=0.4)
    assert script.unit_flight_energy(p, 7) == pytest.approx(0.4 * 7 * 0.5 * p.L * p.v_max**2, rel=1e-12)
