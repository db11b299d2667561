"""Calibrate the UAV mass M (docs/model.md section 7) and print the derivation.

Choice of docs/model.md: M is such that, in the default (``paper``) preset, the median flight
energy ``eps T_end E_u`` of a straight full path (UAV start -> target MD) equals the median
all-local batch cost, over ``--seeds`` scenarios (seeds 0..N-1).

- Flight: ``T_end = ceil(|q0 - w_target| / (v_max L))`` slots (``formulations.mission.tdo.slot_positions``),
  ``E_u = 0.5 M L v_max^2``, so the flight energy is ``M * F`` with ``F = eps T_end 0.5 L v_max^2``
  (linear in M): median(M F) = M median(F).
- All-local cost: every task on its MD, each MD at the frequency minimising
  ``c/f + eps kappa_M c f^2`` within ``[f_md_min, f_md_max]``: the stationary point
  ``f* = (2 eps kappa_M)^(-1/3)`` clipped to the bounds (the function is convex in f, so the
  clip is the minimiser; the same f for every MD because the cost per MD is
  ``(sum c)(1/f + eps kappa_M f^2)``), costed by ``formulations.core.model.evaluate``.

Hence ``M = median(all-local) / median(F)``. Run: ``python scripts/calibrate_mass.py``.
"""

from __future__ import annotations

import argparse

import numpy as np

from formulations.core.model import MD, Decision, evaluate
from formulations.core.scenario import generate, preset_params, target_md
from formulations.mission import tdo


def all_local(scen) -> float:
    """S of the all-local decision with the cost-minimising MD frequency (module doc)."""
    p = scen.params
    f = float(np.clip((2.0 * p.eps * p.kappa_md) ** (-1.0 / 3.0), p.f_md_min, p.f_md_max))
    n, K = scen.n_tasks, scen.K
    z = np.zeros(n)
    d = Decision(site=np.full(n, MD, dtype=np.int64), channels=z, p_md=np.zeros(K), f_md=np.full(K, f), p_uav=z, f_uav=z)
    ev = evaluate(scen, d)
    assert bool(ev.feasible), ev.violations()
    return float(ev.objective)


def unit_flight(scen) -> float:
    """``eps T_end 0.5 L v_max^2``: the flight energy of the straight full path per kg of M."""
    p = scen.params
    path = np.stack([scen.uav_start, scen.mds[target_md(scen)]])
    T_end = len(tdo.slot_positions(path, p.v_max, p.L)) - 1
    return p.eps * T_end * 0.5 * p.L * p.v_max**2


def main(argv=None) -> float:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--preset", default="paper")
    args = ap.parse_args(argv)
    params = preset_params(args.preset)
    local, unit = [], []
    for seed in range(args.seeds):
        scen = generate(params, seed, preset=args.preset)
        if scen.n_tasks == 0:
            continue
        local.append(all_local(scen))
        unit.append(unit_flight(scen))
    local, unit = np.array(local), np.array(unit)
    M = float(np.median(local) / np.median(unit))
    p = params
    f = float(np.clip((2.0 * 0.5 * p.kappa_md) ** (-1.0 / 3.0), p.f_md_min, p.f_md_max))
    print(f"preset {args.preset}, seeds 0..{args.seeds - 1} ({len(local)} with tasks)")
    print(f"v_max = {p.v_max} m/s, L = {p.L} s, E_u = 0.5 M L v_max^2 = {0.5 * p.L * p.v_max**2:g} M J per slot")
    print(f"all-local MD frequency f* = clip((2 eps kappa_M)^(-1/3), f_md_min, f_md_max) (e.g. {f:.4g} Hz at eps = 0.5)")
    print(f"all-local batch cost:   median {np.median(local):.6g}  (quartiles {np.percentile(local, 25):.4g} .. {np.percentile(local, 75):.4g})")
    print(f"flight energy per kg:   median {np.median(unit):.6g}  = eps T_end 0.5 L v_max^2 (quartiles {np.percentile(unit, 25):.4g} .. {np.percentile(unit, 75):.4g})")
    print(f"M = median(all-local) / median(flight per kg) = {np.median(local):.6g} / {np.median(unit):.6g} = {M:.6g} kg")
    print(f"check: median flight energy at M = {np.median(M * unit):.6g}")
    return M


if __name__ == "__main__":
    main()
