"""The MATLAB/Octave example (examples/matlab) as its README runs it: export the set, answer
every instance under Octave, score the answers with ``uavfog bench score``.

Where Octave is not installed the test is skipped and says so (``pytest -rs`` shows the
reason; ``.ci/run`` installs Debian's ``octave`` when it can and runs this test). Oracles:
every instance of the released set has its scored row; the value of each all-local answer is
its closed form ``sum_ij c/f_j + eps kappa_M c f_j^2`` computed here from the exported
scenario (not by the model), and each copied path scores the certificate's R.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from compare.benchset import release

ROOT = Path(__file__).resolve().parents[1]
OCTAVE = shutil.which("octave")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(OCTAVE is None, reason="Octave is not installed (Debian: apt-get install octave), so the "
                                              "MATLAB/Octave example examples/matlab is not run"),
]


def all_local_cost(scen: dict) -> float:
    """The trivial rule's value, in closed form: every task on its MD at the clipped best frequency."""
    p = scen["params"]
    with np.errstate(divide="ignore"):
        best = np.cbrt(np.divide(1.0, 2.0 * np.float64(p["eps"]) * p["kappa_md"]))
    f = min(max(best, p["f_md_min"]), p["f_md_max"])
    c = np.array([t["c"] for t in scen["tasks"]], dtype=float)
    return float(np.sum(c / f + p["eps"] * p["kappa_md"] * c * f**2))


def test_the_octave_example_scores_every_instance(tmp_path):
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
           "MPLBACKEND": "Agg"}
    out = tmp_path / "run"
    proc = subprocess.run(["sh", str(ROOT / "examples" / "matlab" / "run.sh"), str(out)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=900, check=False)
    assert proc.returncode == 0, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    entries = release.load()
    rows = json.loads((out / "scored" / "rows.json").read_text())
    assert [r["id"] for r in rows] == [e.instance.id for e in entries]
    for entry, row in zip(entries, rows):
        assert row["feasible"] and row["reason"] == "", row
        assert row["time_s"] is not None and row["time_s"] >= 0, row
        if entry.instance.kind == "path":
            assert row["objective"] == pytest.approx(entry.certificate["value"], rel=1e-12), row
        else:
            scen = json.loads((out / "export" / "scenarios" / f"{entry.instance.id}.json").read_text())
            assert row["objective"] == pytest.approx(all_local_cost(scen), rel=1e-12), row
        assert row["objective"] >= entry.certificate["bound"] * (1 - 1e-9), row
