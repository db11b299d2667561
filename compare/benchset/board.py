"""Per-instance rows, the leaderboard and the performance profile (docs/bench.md "Scoring").

A row judges one method's answer to one instance against its certificate: ``objective``
(the model's value, None unless feasible), ``feasible``, ``gap_bound = (objective - bound)
/ bound`` (relative gap to the certified bound), ``gap_best = (objective - best) / best``
(negative when the answer beats the best-known value), ``time_s`` and ``reason`` (why an
answer has no value: ``missing``, ``malformed: ...``, ``infeasible: ...``, a method's error).

The leaderboard aggregates per method and family: instances, feasible answers, median and
worst gap to the bound, instances solved (``gap_bound <= SOLVED_GAP``) and the median time.
The performance profile (Dolan and More 2002) of a method is ``rho(tau)``, the fraction of
instances whose ratio ``objective / best-known`` is at most ``tau`` (infeasible: never).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from compare.benchset import SOLVED_GAP
from compare.benchset.answers import Verdict
from compare.benchset.release import Entry
from formulations.core.result import json_value

ROW_FIELDS = ("id", "family", "kind", "method", "objective", "feasible", "bound", "best_known", "gap_bound",
              "gap_best", "time_s", "reason")


@dataclass(frozen=True)
class Row:
    id: str
    family: str
    kind: str
    method: str
    objective: float | None
    feasible: bool
    bound: float
    best_known: float
    gap_bound: float | None
    gap_best: float | None
    time_s: float | None
    reason: str


def make_row(entry: Entry, method: str, verdict: Verdict, time_s: float | None) -> Row:
    """The row of one verdict on one instance (module doc)."""
    c, inst = entry.certificate, entry.instance
    obj = verdict.objective if verdict.feasible else None
    return Row(id=inst.id, family=inst.family, kind=inst.kind, method=method, objective=obj, feasible=verdict.feasible,
               bound=c["bound"], best_known=c["value"], gap_bound=None if obj is None else _rel(obj, c["bound"]),
               gap_best=None if obj is None else _rel(obj, c["value"]), time_s=time_s, reason=verdict.reason)


def _rel(value: float, ref: float) -> float:
    if value == ref:
        return 0.0
    return (value - ref) / abs(ref) if ref != 0 else math.inf


def row_from_json(obj: dict) -> Row:
    return Row(**{k: obj.get(k) for k in ROW_FIELDS})


# ---------------------------------------------------------------------------------------
# Leaderboard
# ---------------------------------------------------------------------------------------


def leaderboard(rows) -> list[dict]:
    """One line per (method, family) in first-seen order, plus each method's ``all`` line."""
    groups: dict[tuple[str, str], list[Row]] = {}
    for r in rows:
        groups.setdefault((r.method, r.family), []).append(r)
        groups.setdefault((r.method, "all"), []).append(r)
    return [_summary(method, family, group) for (method, family), group in groups.items()]


def _summary(method: str, family: str, group: list[Row]) -> dict:
    gaps = np.array([math.inf if r.gap_bound is None else max(r.gap_bound, 0.0) for r in group])
    times = [r.time_s for r in group if r.time_s is not None]
    return {"method": method, "family": family, "instances": len(group), "feasible": sum(r.feasible for r in group),
            "median_gap": float(np.median(gaps)), "worst_gap": float(np.max(gaps)),
            "solved": int(np.sum(gaps <= SOLVED_GAP)), "median_time_s": float(np.median(times)) if times else None}


#: The leaderboard's columns as people read them (``leaderboard.md``, the text output of
#: ``bench run`` and ``bench score``): gaps in percent, times in seconds. JSON keeps fractions.
BOARD_HEADER = ("method", "family", "instances", "feasible", "median gap (%)", "worst gap (%)", "solved",
                "median time (s)")


def board_cells(line: dict) -> list:
    """One leaderboard line under ``BOARD_HEADER``: gaps as percent with 3 significant digits
    (``inf`` when some answer has no value: infeasible, malformed or missing; a JSON null is
    that inf), the median time with 3 (blank without times)."""
    t = line["median_time_s"]
    return [line["method"], line["family"], line["instances"], line["feasible"], _percent(line["median_gap"]),
            _percent(line["worst_gap"]), line["solved"], "" if t is None else f"{t:.3g}"]


def markdown(lines: list[dict]) -> str:
    """The leaderboard as a markdown table (``BOARD_HEADER``, ``board_cells``), families in
    alphabetical order and each method's ``all`` line last."""
    out = ["| " + " | ".join(BOARD_HEADER) + " |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for ln in sorted(lines, key=lambda d: (d["family"] == "all", d["family"], d["method"])):
        out.append("| " + " | ".join(map(str, board_cells(ln))) + " |")
    return "\n".join(out) + "\n"


def _percent(g: float | None) -> str:
    return "inf" if g is None or not math.isfinite(g) else f"{100 * g:.3g}"


# ---------------------------------------------------------------------------------------
# Performance profile
# ---------------------------------------------------------------------------------------


#: Left end of the profile's axis ``tau - 1``: answers within it of the best-known value count as equal to it.
PROFILE_FLOOR = 1e-7


def profile(rows, taus=None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(taus, {method: rho(taus)})`` over the instances each method was scored on; the
    default ``taus`` are ``1 + geomspace(PROFILE_FLOOR, largest finite excess)``."""
    by_method: dict[str, list[float]] = {}
    for r in rows:
        by_method.setdefault(r.method, []).append(performance_ratio(r.objective, r.best_known))
    if taus is None:
        top = max((v for vs in by_method.values() for v in vs if math.isfinite(v)), default=1.0) - 1.0
        taus = 1.0 + np.geomspace(PROFILE_FLOOR, max(top * 1.05, 10 * PROFILE_FLOOR), 300)
    return taus, {m: np.array([np.mean(np.array(v) <= t) for t in taus]) for m, v in by_method.items()}


def performance_ratio(objective: float | None, best_known: float) -> float:
    """``objective / best_known``, at least 1; inf for no answer. A best-known value of 0 (a
    batch with nothing to serve: every cost is >= 0) is met only by an objective of 0 (ratio
    1); any other answer is infinitely worse (ratio inf), never "as good"."""
    if objective is None:
        return math.inf
    if objective <= best_known:
        return 1.0
    return objective / best_known if best_known > 0 else math.inf


def plot_profile(rows, path: str | Path, title: str) -> Path:
    """The performance-profile figure (PNG) and its CSV beside it (``<stem>.csv``). The axis
    is ``tau - 1`` on a log scale (ratios here are close to 1)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    taus, rho = profile(rows)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for method, values in rho.items():
        ax.step(taus - 1.0, values, where="post", label=method)
    ax.set_xscale("log")
    ax.set_xlabel("tau - 1 (objective / best-known value - 1)")
    ax.set_ylabel("fraction of instances within tau")
    ax.set_ylim(0, 1.02)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    with open(path.with_suffix(".csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["tau", *rho])
        for k, t in enumerate(taus):
            w.writerow([f"{t:.10g}", *(f"{v[k]:.6g}" for v in rho.values())])
    return path


# ---------------------------------------------------------------------------------------
# Writing a run's or a score's outputs
# ---------------------------------------------------------------------------------------


def write_outputs(rows, out: str | Path, *, reference=(), title: str = "uavfog-bench/1") -> dict:
    """``rows.csv``, ``rows.json``, ``leaderboard.md`` and ``profile.png`` (with ``profile.csv``)
    in ``out``; ``reference``: rows of other methods (the released leaderboard's) drawn in
    the profile on the same instances."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = list(rows)
    with open(out / "rows.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=ROW_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in asdict(r).items()})
    (out / "rows.json").write_text(json.dumps(json_value([asdict(r) for r in rows]), indent=1) + "\n")
    lines = leaderboard(rows)
    (out / "leaderboard.md").write_text(markdown(lines))
    ids, methods = {r.id for r in rows}, {r.method for r in rows}
    shown = rows + [r for r in reference if r.id in ids and r.method not in methods]
    plot_profile(shown, out / "profile.png", title)
    return {"rows": str(out / "rows.csv"), "leaderboard": str(out / "leaderboard.md"), "profile": str(out / "profile.png"),
            "summary": [ln for ln in lines if ln["family"] == "all"]}
