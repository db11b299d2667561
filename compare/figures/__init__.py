"""The paper's figures (section V) and ours, one module per figure, and what they share.

Every figure module has ``NAME``, ``TITLE``, ``runs(ctx) -> Plan`` (the runs it needs,
tagged, plus the methods that are missing) and ``draw(ctx, plan, rows, out) ->
FigureResult`` (PNG + the CSV it was drawn from, and its numbers for ``summary.json``),
and runs alone: ``python -m compare.figures.<module> --out DIR`` (same store as
``uavfog reproduce``). A figure whose methods are missing is skipped with a note, never
faked.

Profiles (``PROFILES``): ``tiny`` (tests: ``small`` preset, tiny budgets), ``quick`` and
``full`` (``paper`` preset; full = 50 runs per method, as the paper). Scenario r of a
sweep is ``generate(preset, seed_r)`` with ``seed_r`` from the r-th child of
``SeedSequence(root).spawn``, shared by every figure, so methods are compared on the
same batches.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare.sweep import Run, ScenarioSpec, Unavailable, make_run, scenario_spec
from formulations.core.errors import InputError
from formulations.core.result import ANSWER_STATUSES

#: Figure modules, in the paper's order, then ours.
FIGURES = ("fig3_convergence", "fig4_assignment", "fig5_channels", "fig6_consumption",
           "fig7_trajectory", "fig8_reduction", "fig_gap", "fig_scale", "fig_mass", "fig_channel_regime", "fig_global",
           "fig_stream", "fig_fleet", "fig_fleet_stop")

#: docs/model.md section 7: M-dependent claims are also reported at M times these factors.
M_FACTORS = (0.1, 0.3, 1.0, 3.0, 10.0)


@dataclass(frozen=True, kw_only=True)
class Profile:
    """Size of a reproduction: runs per method, preset, budgets (``"kind:method"`` -> settings).

    ``slots``: slot positions per run in Fig. 6; every TDO and ACO mission uses the exact
    stop search (``formulations.mission.tdo.search``); ``mission_L``: the slot length ``L``
    (s) of the missions (a scenario override; None keeps the preset's 0.1 s, 1 m per slot).
    ``eps t E_u`` is the same at any ``L`` for the same distance flown (``E_u`` is
    proportional to ``L``, ``t`` to ``1 / L``), so a longer slot only restricts the stops to
    a coarser grid along the path; ``sensitivity_runs``: scenarios of the mission regime
    (``fig_mass``: M sweep, flight model, MD layout, link model); ``channel_runs``:
    scenarios per (N_c, R_comm) cell of the channel regime (``fig_channel_regime``);
    ``global_runs``: scenarios per MD layout on which every mission is compared with the
    global stop (``fig_global``), ``global_lattice``: the S*(q) field figure's lattice side;
    ``stream_runs``: scenarios per flight model of the stream figure (``fig_stream``), on
    the preset ``stream_preset`` with the horizons ``stream_epochs``; ``fleet_stop_runs``:
    scenarios of the fleet placement figure (``fig_fleet_stop``), whose certified placements
    stop after ``fleet_stop_iterations`` iterations of their search each (``termination.max_iterations``:
    a budget of work, not of time, so the figure is the same on any machine; a cut one keeps
    its valid bound).
    """

    name: str
    runs: int
    preset: str
    slots: int
    mission_L: float | None
    sensitivity_runs: int
    channel_runs: int
    global_runs: int
    global_lattice: int
    stream_runs: int
    stream_preset: str
    stream_epochs: tuple[int, ...]
    fleet_stop_runs: int
    fleet_stop_iterations: int
    settings: dict = field(default_factory=dict)

    def budget(self, kind: str, method: str) -> dict:
        return dict(self.settings.get(f"{kind}:{method}", {}))


def _budget(iterations: int, **others) -> dict:
    """Settings with ``termination.max_iterations = iterations`` and ``others``."""
    return {**others, "termination": {"max_iterations": iterations}}


def _swarm(n: int, iterations: int) -> dict:
    return _budget(iterations, n_particles=n)


_OMPL = {"termination": {"max_iterations": 20000, "time_limit": 60.0}}
#: With CA the exact search solves most slots of a path: its bound is on S*, and CA's
#: objective lies a few % above S* while S* varies less than that within a range piece
#: (docs/tdo.md "Cost"). At the model's 1 m slots that is thousands of CA solves per
#: mission, so ``quick`` and ``full`` fly the missions with 50 m slots (``mission_L = 5 s``)
#: and ``tiny`` (the test suite's end-to-end run) with 10 m slots.
#: ``quick`` keeps 2 scenarios per regime variant and per channel cell: a TDO/ACO mission
#: costs 10-200 s on 2 loaded cores and an exact solve at R_comm = 8000 up to ~40 s; and 2
#: scenarios per MD layout against the global stop (~20-60 s each) with a 6 x 6 field lattice;
#: its streams are ``small`` scenarios (a ``best`` node solve there takes ~0.2 s, ~1 s on
#: ``paper``, and a greedy policy solves up to 9 nodes per epoch), 1 per flight model at
#: H = 1, 3 and 10: 6 runs, 54 s of CPU with the imports of the 3 processes (``reproduce
#: --quick --only stream --jobs 2``, 2026-12-22: 130 s of wall time at a load of 5-7); its
#: fleet placements are 2 scenarios at U = 1..4, each certified placement within 100,000
#: iterations of its search (``fig_fleet_stop``; the two scenarios need 65, 433, 10,649 and
#: 73,983 iterations at U = 1..4, and 11, 139, 756 and 2,030: every placement certified, the
#: largest in 21 s of CPU, 0.28 ms per iteration, 2026-12-22). A budget of work, where a 20 s
#: wall-clock limit had cut two placements on a loaded machine and none on an idle one.
#: ``full``: 50 scenarios per point of the paper's figures (as the paper), 10 per regime
#: variant and MD layout, 20 per channel cell, the paper's own budgets (CA: 40 particles,
#: 100 iterations) in every mission, 2 ``paper`` streams per flight model up to H = 30;
#: within the 60-minute budget on 2 cores.
PROFILES = {
    "tiny": Profile(name="tiny", runs=2, preset="small", slots=3, mission_L=1.0, sensitivity_runs=1, channel_runs=1, global_runs=1, global_lattice=3,
                    stream_runs=1, stream_preset="small", stream_epochs=(1, 2), fleet_stop_runs=1, fleet_stop_iterations=2_000, settings={
        "solve:pso": _swarm(8, 8), "solve:ca": _swarm(8, 8),
        "solve:ga": _budget(8, pop_size=8),
        "plan:aco": _budget(5, n_ants=4), "plan:ompl": {"termination": {"max_iterations": 2000, "time_limit": 30.0}},
        "mission:ca": {"assign": _swarm(8, 8), "planner": _budget(5, n_ants=4)},
        "mission:pso": {"assign": _swarm(8, 8)},
        "mission:ga": {"assign": _budget(8, pop_size=8)},
    }),
    "quick": Profile(name="quick", runs=10, preset="paper", slots=6, mission_L=5.0, sensitivity_runs=2, channel_runs=2, global_runs=2, global_lattice=6,
                     stream_runs=1, stream_preset="small", stream_epochs=(1, 3, 10), fleet_stop_runs=2, fleet_stop_iterations=100_000,
                     settings={
        "plan:aco": _budget(50), "plan:ompl": _OMPL,
        "mission:ca": {"assign": _swarm(20, 30), "planner": _budget(50)},
        "mission:pso": {"assign": _swarm(20, 30)},
    }),
    "full": Profile(name="full", runs=50, preset="paper", slots=11, mission_L=5.0, sensitivity_runs=10, channel_runs=20, global_runs=10, global_lattice=12,
                    stream_runs=2, stream_preset="paper", stream_epochs=(1, 3, 10, 30), fleet_stop_runs=5,
                    fleet_stop_iterations=250_000, settings={
        "plan:ompl": _OMPL,
    }),
}


@dataclass(frozen=True, kw_only=True)
class Context:
    """A sweep's profile and root seed, the methods compared, the users' settings, the image format.

    ``methods``: the gap figure's methods instead of its own list (None: ``fig_gap.METHODS``),
    and a filter of the other figures: one runs only if every assignment method its runs
    use is among ``methods`` and ``extra_methods`` (``skip_reason``);
    ``extra_methods``: registered methods added to the gap figure's, e.g. an outside method
    registered with ``formulations.registry.register`` or the ``uavfog.methods`` entry points
    (docs/plugins.md); ``options``: ``{(kind, method): settings}`` (``--option``) applied to every
    run of that method after the profile's budget; ``image_format``: ``png``, ``svg`` or ``pdf``.
    """

    profile: Profile
    root: int = 2022
    methods: tuple[str, ...] | None = None
    extra_methods: tuple[str, ...] = ()
    options: dict = field(default_factory=dict)
    image_format: str = "png"

    def compared(self, default: tuple[str, ...]) -> tuple[str, ...]:
        """The methods a comparison figure runs: ``methods`` (or ``default``) then the extras, once each."""
        return tuple(dict.fromkeys((default if self.methods is None else self.methods) + self.extra_methods))

    def skip_reason(self, plan: "Plan") -> str | None:
        """Why ``methods`` leaves the figure of ``plan`` out, or None: it runs when every
        assignment method of its runs is chosen (``methods`` or ``extra_methods``) and at
        least one is."""
        if self.methods is None:
            return None
        used = tuple(dict.fromkeys(run.method for run in plan.runs() if run.kind in ("solve", "mission", "stream")))
        chosen = set(self.methods) | set(self.extra_methods)
        left_out = [m for m in used if m not in chosen]
        if len(left_out) == len(used):
            return f"skipped: runs none of --methods (it runs {', '.join(used) or 'planners only'})"
        return f"skipped: also needs {', '.join(left_out)}, not in --methods" if left_out else None

    def user_settings(self, kind: str, method: str, where: dict | None) -> dict:
        """The ``--option`` settings of a run: its method's (a mission: ``assign`` and ``planner``;
        a stream: ``assign``)."""
        where = where or {}
        if kind == "solve":
            return self.options.get(("assignment", method), {})
        if kind == "plan":
            return self.options.get(("planner", method), {})
        out = {"assign": self.options.get(("assignment", method), {})}
        planner = where.get("planner", "straight")
        if planner != "straight" and where.get("stop") != "global":
            out["planner"] = self.options.get(("planner", planner), {})
        return {k: v for k, v in out.items() if v}

    def spec(self, r: int, *, preset: str | None = None, **overrides) -> ScenarioSpec:
        """Scenario r of ``preset`` (default the profile's): seed from the r-th
        ``SeedSequence(root).spawn`` child."""
        child = np.random.SeedSequence(self.root, spawn_key=(r,))
        return scenario_spec(preset or self.profile.preset, int(child.generate_state(1)[0]), **overrides)

    def mission_spec(self, r: int, **overrides) -> ScenarioSpec:
        """Scenario r for a mission run: ``spec`` with the profile's slot length ``mission_L``."""
        if self.profile.mission_L is not None:
            overrides = {"L": self.profile.mission_L, **overrides}
        return self.spec(r, **overrides)


@dataclass
class Plan:
    """A figure's runs, each with tags (run index, method, slot, ...), and what is missing."""

    ctx: Context
    items: list = field(default_factory=list)  # (tags, Run)
    missing: set = field(default_factory=set)
    #: Scenario overrides the model does not accept (yet): ``"name=value" -> reason``; the
    #: runs that need them are left out and the figure says so.
    rejected: dict = field(default_factory=dict)

    def add(self, tags: dict, kind: str, method: str, spec: ScenarioSpec, *, where=None, settings=None) -> Run | None:
        """Add one run with the profile's budget (plus ``settings``); None if its method is
        missing or its scenario's overrides are rejected (``rejected``)."""
        budget = merged(merged(self.ctx.profile.budget(kind, method), settings or {}),
                        self.ctx.user_settings(kind, method, where))
        try:
            run = make_run(kind, method, spec, root=self.ctx.root, settings=budget, where=where)
        except Unavailable as exc:
            self.missing.add(str(exc))
            return None
        except InputError as exc:
            if not spec.overrides:
                raise
            self.rejected[", ".join(f"{k}={v!r}" for k, v in spec.overrides)] = str(exc)
            return None
        self.items.append((dict(tags, method=method), run))
        return run

    def runs(self) -> list[Run]:
        return [run for _, run in self.items]


def merged(base: dict, extra: dict) -> dict:
    """``base`` updated by ``extra``, nested dicts merged key by key (a new dict)."""
    out = dict(base)
    for k, v in extra.items():
        out[k] = merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


@dataclass(kw_only=True)
class FigureResult:
    """What a figure produced: files, its numbers for ``summary.json``, notes."""

    name: str
    title: str
    status: str = "ok"
    files: list = field(default_factory=list)
    claims: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def to_json(self) -> dict:
        return {"title": self.title, "status": self.status, "files": self.files, "notes": self.notes}


def not_available(name: str, title: str, missing) -> FigureResult:
    reason = "not available: " + ", ".join(sorted(missing))
    return FigureResult(name=name, title=title, status=reason, notes=[reason])


def joined(plan: Plan, rows: dict) -> list[tuple[dict, dict]]:
    """``(tags, outputs)`` for every planned run that has a row."""
    return [(tags, rows[run.key]["outputs"]) for tags, run in plan.items if run.key in rows]


def answers_by_size(plan: Plan, rows: dict, tag: str, value: str, entry) -> dict:
    """``(run, U) -> tags[tag] -> entry(outputs)`` of the planned runs that answered: a row
    whose ``value`` is set and whose status is an answer (``ANSWER_STATUSES``)."""
    out: dict = {}
    for tags, o in joined(plan, rows):
        if o.get(value) is not None and o.get("status") in ANSWER_STATUSES:
            out.setdefault((tags["run"], tags["U"]), {})[tags[tag]] = entry(o)
    return out


def per_size(table: list[tuple], sizes, names, entry) -> dict:
    """``str(U) -> name -> entry(name, rows)`` for each size U and name with CSV rows
    ``(run, U, name, ...)`` in ``table``."""
    out: dict = {}
    for U in sizes:
        for name in names:
            mine = [row for row in table if row[1] == U and row[2] == name]
            if mine:
                out.setdefault(str(U), {})[name] = entry(name, mine)
    return out


def spread(values) -> dict:
    """Spread over runs: n, mean, std (ddof 1), min, quartiles, max of the finite values."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"n": 0}
    q = np.percentile(v, [0, 25, 50, 75, 100])
    return {"n": int(v.size), "mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "min": float(q[0]), "q25": float(q[1]), "median": float(q[2]), "q75": float(q[3]), "max": float(q[4])}


def reduction(reference: float, value: float) -> float:
    """Relative reduction ``(ref - value) / ref`` (paper Fig. 8's axis)."""
    return (reference - value) / reference if reference else float("nan")


# ---------------------------------------------------------------------------------------
# A mission row's stop: the one place that reads stop numbers from the store
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class StopNumbers:
    """A TDO/ACO mission's stop (docs/model.md section 7): ``L = L(t*)``, ``t_stop = t*``,
    ``T_end``, ``stop_fraction = t*/T_end``, ``L_start = L(0)`` and ``L_end = L(T_end)``
    (what the same method without TDO pays on this path)."""

    L: float
    t_stop: int
    T_end: int
    stop_fraction: float
    L_start: float
    L_end: float

    def saving_vs_end(self) -> float:
        """``1 - L(t*) / L(T_end)``: against flying to the end (CA's mission on the same path)."""
        return reduction(self.L_end, self.L)

    def saving_vs_better_endpoint(self) -> float:
        """``1 - L(t*) / min(L(0), L(T_end))`` (docs/model.md section 7): cannot be inflated by M."""
        return reduction(min(self.L_start, self.L_end), self.L)


def stop_numbers(outputs: dict) -> StopNumbers:
    """The stop of a mission row (``MissionResult.to_json``, docs/interface.md ``mission``):
    every stop number sits at the top level of the row; ``outputs["stop_kind"]`` says whether TDO
    chose the stop (else it is the path's end)."""
    return StopNumbers(L=outputs["L"], t_stop=outputs["t_stop"], T_end=outputs["T_end"],
                       stop_fraction=outputs["stop_fraction"], L_start=outputs["L_start"], L_end=outputs["L_end"])


def write_csv(path: Path, header, rows) -> str:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path.name


def figure(ncols: int = 1, figsize=(6.4, 4.2)):
    """A new matplotlib figure of ``ncols`` panels side by side on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(1, ncols, figsize=figsize)


def size_axes(axes, sizes, xlabel: str) -> None:
    """Panels against the fleet size: ticks at ``sizes``, ``xlabel``, a small legend."""
    for ax in axes:
        ax.set_xticks(sizes)
        ax.set_xlabel(xlabel)
        ax.legend(fontsize=7)


def size_median(by_size: dict, U: int, name: str, key: str) -> float:
    """The median of the spread ``by_size[str(U)][name][key]`` (NaN without data): a point
    of a curve against the fleet size."""
    s = by_size.get(str(U), {}).get(name, {}).get(key, {})
    return s["median"] if s.get("n") else math.nan


def save(fig, path: Path, image_format: str = "png", **layout) -> str:
    """Write ``fig`` as ``path`` with the suffix of ``image_format`` (png, svg, pdf); the file name.
    ``layout``: arguments of ``tight_layout`` (e.g. ``rect`` to keep room for a legend)."""
    import matplotlib.pyplot as plt

    path = Path(path).with_suffix(f".{image_format}")
    fig.tight_layout(**layout)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path.name
