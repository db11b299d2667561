"""Ours: where a fleet should stand, the mission cost L against the fleet size (docs/model.md section 13).

On ``profile.fleet_stop_runs`` scenarios of the ``small`` preset with ``K = 8`` MDs and a
tenth of its mass ``M`` (``CITY``: flying pays, and every certified placement up to U = 3
ends in seconds), each with U = 1, ..., 4 UAVs (the scenario parameter ``n_uav``: the MDs,
obstacles and tasks of a seed are the same for every U, the first UAV starts where the
single one does), four fleet missions through the one mission entry point:

- ``global``: the certified global placement (``formulations.mission.fleet_stop``; U = 1 is
  the global stop of section 9) with ``best``, stopped after ``profile.fleet_stop_iterations``
  iterations of its search (a cut run answers its best placement so far with a valid
  ``lower_bound``; a budget of work, so the figure does not depend on the machine's load);
- ``kmeans``: the k-means placement with ``best``; ``stay``: every UAV at its start with
  ``best``; ``tdo``: per-UAV TDO (each UAV the paper's TDO toward the busiest MD of its
  k-means cluster, CA), all from ``formulations.mission.fleet_missions``.

Per mission and U: ``L`` over the certified ``L_glob`` with one UAV on the same scenario
(the reference, 1 on the plot) and ``L`` over the certified placement's ``L`` with the same U
(the baselines' excess). Invariant (``bound_violations``): the placement's ``lower_bound``
is never above the ``L`` of a grid placement (``global``, ``kmeans``, ``stay``, the same U);
per-UAV TDO stops between cell centres on segments that may cross obstacles, so it may come
out below.
"""

from __future__ import annotations

from pathlib import Path

from compare.figures import (FigureResult, Plan, answers_by_size, figure, not_available, per_size, save, size_axes, size_median, spread,
                             write_csv)
from formulations.core.scenario import preset_params

NAME = "fleet_stop"
TITLE = "Where a fleet should stand: the mission cost L against the fleet size"
SIZES = (1, 2, 3, 4)
#: The missions: name -> (assignment method, where).
MISSIONS = {"global": ("best", {"stop": "global"}), "kmeans": ("best", {"stop": "kmeans"}),
            "tdo": ("ca", {"planner": "straight", "stop": "search"}), "stay": ("best", {"stop": "stay"})}
#: The certified placement, the reference of every ratio.
REFERENCE = "global"
#: The missions whose stops the certified placement searches over (its bound holds for them).
GRID_PLACEMENTS = ("global", "kmeans", "stay")
#: The scenarios' preset and overrides (module doc).
PRESET = "small"
CITY = {"K": 8, "M": preset_params(PRESET).M / 10}
#: Relative slack of the invariant (the bounds carry their own safety margins).
TOL = 1e-7


def fleet_spec(ctx, r: int, U: int):
    """Scenario r of the city with ``U`` UAVs (one UAV: no ``n_uav`` override)."""
    return ctx.spec(r, preset=PRESET, **CITY) if U == 1 else ctx.spec(r, preset=PRESET, n_uav=U, **CITY)


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    budget = {"global": {"termination": {"max_iterations": ctx.profile.fleet_stop_iterations}}}
    for r in range(ctx.profile.fleet_stop_runs):
        for U in SIZES:
            spec = fleet_spec(ctx, r, U)
            for name, (method, where) in MISSIONS.items():
                plan.add({"run": r, "U": U, "mission": name}, "mission", method, spec, where=where,
                         settings=budget if name == REFERENCE else None)
    return plan


def collect(plan: Plan, rows: dict) -> dict:
    """``(run, U) -> mission -> {"L", "LB", "status"}`` of the runs with an answer."""
    return answers_by_size(plan, rows, "mission", "L", lambda o: {
        "L": o["L"], "LB": o.get("lower_bound"), "status": o["status"]})


def relative(values: dict) -> list[tuple]:
    """CSV rows ``(run, U, mission, L, lower_bound, status, L / L_glob(1), L / L_glob(U),
    lower_bound / L_glob(1))`` of every run whose scenario has the certified placement with
    one UAV and with U."""
    table = []
    for (r, U), by_mission in sorted(values.items()):
        single, same = values.get((r, 1), {}).get(REFERENCE), by_mission.get(REFERENCE)
        if single is None or same is None:
            continue
        for m, v in by_mission.items():
            lb = v["LB"] if m == REFERENCE else None
            table.append((r, U, m, v["L"], lb, v["status"], v["L"] / single["L"], v["L"] / same["L"],
                          None if lb is None else lb / single["L"]))
    return table


def bound_violations(values: dict) -> list[tuple]:
    """``(run, U, mission)`` where the certified placement's bound lies above the ``L`` of a
    grid placement with the same U."""
    bad = []
    for (r, U), by_mission in sorted(values.items()):
        lb = by_mission.get(REFERENCE, {}).get("LB")
        if lb is None:
            continue
        bad += [(r, U, m) for m, v in by_mission.items() if m in GRID_PLACEMENTS and lb > v["L"] + TOL * abs(v["L"])]
    return bad


def summarise(table: list[tuple]) -> dict:
    """``U -> mission -> {"ratio", "excess"[, "bound", "certified", "n"]}`` over runs: spreads
    of ``L / L_glob(1)`` and ``L / L_glob(U) - 1``; the placement's bound ratio and how many
    of its runs are certified (status ``optimal``)."""
    def entry(m, mine):
        out = {"ratio": spread([row[6] for row in mine]), "excess": spread([row[7] - 1 for row in mine])}
        if m == REFERENCE:
            out.update(bound=spread([row[8] for row in mine]), certified=sum(row[5] == "optimal" for row in mine),
                       n=len(mine))
        return out

    return per_size(table, SIZES, MISSIONS, entry)


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if plan.missing:
        return not_available(NAME, TITLE, plan.missing)
    values = collect(plan, rows)
    table = relative(values)
    if not table:
        return not_available(NAME, TITLE, {"no certified placement with one UAV and with the fleet"})
    csv_name = write_csv(out / "fig_fleet_stop.csv", ("run", "U", "mission", "L", "lower_bound", "status",
                                                      "L_over_single", "L_over_placement", "bound_over_single"), table)
    by_size = summarise(table)
    png = _plot(by_size, out / "fig_fleet_stop.png", ctx.image_format)
    fleet = {"runs": len({row[0] for row in table}), "sizes": list(SIZES), "preset": PRESET,
             "iterations": ctx.profile.fleet_stop_iterations, "by_size": by_size, "bound_violations": bound_violations(values)}
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], tables={"fleet_stop": fleet})


def _plot(by_size: dict, path: Path, image_format: str) -> str:
    fig, (cost, excess) = figure(2, (11, 4.4))
    for k, m in enumerate(MISSIONS):
        cost.plot(SIZES, [size_median(by_size, U, m, "ratio") for U in SIZES], marker="o", color=f"C{k}", label=m)
        if m != REFERENCE:
            excess.plot(SIZES, [100 * size_median(by_size, U, m, "excess") for U in SIZES], marker="o", color=f"C{k}", label=m)
    cost.plot(SIZES, [size_median(by_size, U, REFERENCE, "bound") for U in SIZES], color="k", ls="--", marker="v",
              label="certified lower bound")
    cost.axhline(1.0, color="0.5", ls=":", label="one UAV, certified (the reference)")
    cost.set_ylabel("median L / L_glob(one UAV)")
    excess.set_ylabel("median L / L_glob(U) - 1 (%)")
    size_axes((cost, excess), SIZES, "UAVs U")
    fig.suptitle(TITLE)
    return save(fig, path, image_format)


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
