"""``uavfog reproduce``: plan every figure's runs, execute the missing ones, draw, report.

1. Each figure module (``compare.figures.FIGURES``) lists its runs for the profile; runs
   shared by figures (same key) are executed once.
2. ``compare.sweep.run_sweep`` executes the runs the store lacks (joblib or Dask) and
   writes each row as it finishes, so a killed reproduction resumes where it stopped.
3. Each figure draws its PNG and CSV from the store's rows; ``compare.report`` writes
   ``summary.json`` and ``report.md``.
"""

from __future__ import annotations

import importlib
import time
import traceback
from dataclasses import replace
from pathlib import Path

from compare import report
from compare.figures import FIGURES, PROFILES, Context, FigureResult
from compare.store import Store
from compare.sweep import run_sweep, used_specs
from formulations.core.errors import InputError


def figure_module(name: str):
    """A figure module by its file name (``fig3_convergence``) or ``NAME`` (``fig3``)."""
    for module_name in FIGURES:
        module = importlib.import_module(f"compare.figures.{module_name}")
        if name in (module_name, module.NAME):
            return module
    raise KeyError(name)


def reproduce(out, *, profile: str = "quick", runs: int | None = None, jobs: int = 1, backend: str = "local",
              scheduler: str | None = None, db=None, only=None, root: int = 2022, progress: bool = True,
              write_report: bool = True, methods=None, extra_methods=(), options=None, image_format: str = "png") -> dict:
    """Run the reproduction into directory ``out``; returns the summary (also in ``out/summary.json``
    and ``out/report.md`` unless ``write_report`` is False: a figure script run alone).

    ``methods`` (replacing the gap figure's list and restricting every other figure to
    those that need no other assignment method) and ``extra_methods`` (added to the gap
    figure's) name registered assignment methods; ``options``: ``{(kind, method): settings}``
    for every run of that method (``compare.figures.Context``, docs/plugins.md)."""
    started = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    prof = PROFILES[profile] if runs is None else replace(PROFILES[profile], runs=runs)
    ctx = Context(profile=prof, root=root, methods=None if methods is None else tuple(methods),
                  extra_methods=tuple(extra_methods), options=dict(options or {}), image_format=image_format)
    modules = [figure_module(n) for n in (only or FIGURES)]
    plans, results = plan_figures(ctx, modules)
    all_runs = [r for plan in plans.values() for r in plan.runs()]
    check_options_used(ctx, all_runs)
    db_path = Path(db) if db else out / "results.sqlite"
    with Store(db_path) as store:
        stats = run_sweep(all_runs, store, backend=backend, jobs=jobs, scheduler=scheduler,
                          label=f"reproduce ({prof.name})", progress=progress)
        rows = store.get(r.key for r in all_runs)
    for m in modules:
        if m.NAME not in plans:
            continue
        try:
            results[m.NAME] = m.draw(ctx, plans[m.NAME], rows, out)
        except Exception as exc:  # noqa: BLE001 -- one broken figure must not hide the others; reported, exit 1
            detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
            results[m.NAME] = FigureResult(name=m.NAME, title=m.TITLE, status=f"error: {detail}")
    results = {m.NAME: results[m.NAME] for m in modules}
    summary = report.build_summary(results, profile=prof, stats=stats, wall_time_s=time.perf_counter() - started,
                                   db=str(db_path), compute_time_s=sum(row["wall_time_s"] for row in rows.values()))
    if write_report:
        report.write(out, summary)
    return summary


def plan_figures(ctx: Context, modules) -> tuple[dict, dict]:
    """``(name -> Plan, name -> FigureResult)``: the plans of the figures that run and, for
    those ``ctx.methods`` leaves out (``Context.skip_reason``), a "skipped" result naming why."""
    plans, skipped = {}, {}
    for m in modules:
        plan = m.runs(ctx)
        reason = None if getattr(m, "COMPARES_CHOSEN_METHODS", False) else ctx.skip_reason(plan)
        if reason:
            skipped[m.NAME] = FigureResult(name=m.NAME, title=m.TITLE, status=reason, notes=[reason])
        else:
            plans[m.NAME] = plan
    return plans, skipped


def check_options_used(ctx: Context, runs) -> None:
    """InputError if an ``--option`` names a method that no planned run uses (it would be ignored)."""
    used = {(s.kind, s.name) for s in used_specs(runs)}
    for kind, name in ctx.options:
        if (kind, name) not in used:
            raise InputError(f"--option {name}.*: no run of the chosen figures uses the {kind} method {name!r}")
