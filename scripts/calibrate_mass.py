"""Calibrate the UAV mass M by break-even (docs/model.md section 7) and print the derivation.

Rule: over ``paper`` scenarios with seeds ``0..N-1`` (default 200), on the straight path
from the UAV start to the target MD,

- ``G_s = S*(q(0)) - S*(q(T_end))``: what flying to the end gains, ``S*`` the ``exact``
  method's objective (certified gap <= 1e-3) at the start and at the target;
- ``F_s(M) = eps T_end E_u(M)``, the flight term of ``formulations.core.flight`` under
  ``flight_model = paper`` (``E_u = 0.5 M L v_max^2``, the one definition of the flight
  energy): what it costs, linear in M, ``F_s(M) = M u_s`` with ``u_s = F_s(1)``;

M solves ``median_s F_s(M) = median_s G_s``. Because ``M > 0`` scales every ``F_s`` by the
same factor, ``median_s (M u_s) = M median_s u_s`` exactly (a positive scaling commutes
with the median), so ``M = median G / median u``. (This is not ``median(G / u)``, the
median of per-seed break-even masses.)

Also printed: a bootstrap 90 % interval (seeds resampled with replacement, the same ratio
on each resample, percentiles 5 and 95) and the implied batches per flight under
``flight_model = rotary``: ``n = P(v_max) L / E_u(M)``, the number of batches a physical
UAV must serve per flight for its per-batch share of the propulsion energy to equal the
calibrated ``E_u``. Run: ``python scripts/calibrate_mass.py [--seeds 200] [--jobs 2]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from joblib import Parallel, delayed

from formulations.assignment import exact
from formulations.core import flight
from formulations.core.scenario import generate, preset_params, target_md
from formulations.mission.slots import slot_positions


def paper_flight(params, M: float = 1.0):
    """``params`` under the paper's flight model (linear in M) with mass ``M``."""
    return params.with_(flight_model="paper", M=M)


def unit_flight_energy(params, T_end: int) -> float:
    """``u = F(1)``: the weighted flight term of ``T_end`` slots per kg (``flight.flight_energy``)."""
    return float(flight.flight_energy(paper_flight(params), T_end))


def gain_and_unit(seed: int, preset: str = "paper") -> dict:
    """One seed: ``S*`` at the start and at the target, ``G``, and ``u`` (``unit_flight_energy``)."""
    scen = generate(preset_params(preset), seed, preset=preset)
    if scen.n_tasks == 0:
        return {"seed": seed, "empty": True}
    p = scen.params
    path = np.stack([scen.uav_start, scen.mds[target_md(scen)]])
    T_end = len(slot_positions(path, p.v_max, p.L)) - 1
    S = []
    for q in path:
        res = exact.solve(scen, at=q, rng=seed)
        S.append(float(res.objective))
    return {"seed": seed, "empty": False, "S0": S[0], "S_end": S[1], "G": S[0] - S[1], "T_end": T_end,
            "eps": p.eps, "u": unit_flight_energy(p, T_end)}


def break_even(G: np.ndarray, u: np.ndarray) -> float:
    """``M`` with ``median(M u) = median(G)`` (module doc)."""
    return float(np.median(G) / np.median(u))


def bootstrap(G: np.ndarray, u: np.ndarray, n: int = 2000, seed: int = 0) -> tuple[float, float]:
    """5th and 95th percentiles of ``break_even`` over seed resamples."""
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(G), size=(n, len(G)))
    Ms = np.median(G[idx], axis=1) / np.median(u[idx], axis=1)
    return float(np.percentile(Ms, 5)), float(np.percentile(Ms, 95))


def main(argv=None) -> float:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None, help="also write the per-seed rows to this file")
    args = ap.parse_args(argv)
    started = time.perf_counter()
    rows = Parallel(n_jobs=args.jobs, verbose=5)(delayed(gain_and_unit)(s, args.preset) for s in range(args.seeds))
    used = [r for r in rows if not r["empty"]]
    G = np.array([r["G"] for r in used])
    u = np.array([r["u"] for r in used])
    M = break_even(G, u)
    lo, hi = bootstrap(G, u)
    p = preset_params(args.preset)
    E_u = flight.slot_energy(paper_flight(p, M))
    P = flight.propulsion_power(p, p.v_max)
    print(f"preset {args.preset}, seeds 0..{args.seeds - 1} ({len(used)} with tasks), {time.perf_counter() - started:.0f} s")
    print(f"G = S*(q(0)) - S*(q(T_end)): median {np.median(G):.6g} (quartiles {np.percentile(G, 25):.4g} .. "
          f"{np.percentile(G, 75):.4g}; {np.mean(G < 0):.0%} of seeds negative); median G / S*(q(0)) "
          f"{np.median(G / np.array([r['S0'] for r in used])):.3g}")
    print(f"u = eps T_end E_u(1 kg) (flight energy per kg): median {np.median(u):.6g} "
          f"(quartiles {np.percentile(u, 25):.4g} .. {np.percentile(u, 75):.4g})")
    print(f"M = median G / median u = {np.median(G):.6g} / {np.median(u):.6g} = {M:.6g} kg; "
          f"bootstrap 90 % interval [{lo:.4g}, {hi:.4g}] kg (2000 resamples of the seeds)")
    print(f"check: median flight energy at M = {np.median(M * u):.6g}")
    print(f"E_u(M) = {E_u:.4g} J per slot; rotary P(v_max) L = {P * p.L:.4g} J per slot: "
          f"{P * p.L / E_u:.4g} batches per flight (interval {P * p.L / flight.slot_energy(paper_flight(p, hi)):.4g} .. "
          f"{P * p.L / flight.slot_energy(paper_flight(p, lo)):.4g})")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    print(f"done in {time.perf_counter() - started:.0f} s", file=sys.stderr)
    return M


if __name__ == "__main__":
    main()
