"""Start-up: the CLI's ``--help`` and ``--version`` import no solver, no numba and no scipy
(they load where they are used), and a kernel built on first use (``formulations.core.jit``)
computes what numba's decorator computes, calling other such kernels."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from formulations.core.jit import Kernel, njit

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numba", "llvmlite", "scipy", "cvxpy", "casadi", "pyscipopt", "highspy", "ompl", "matplotlib", "networkx",
         "gymnasium")

IMPORTED_AFTER = """
import json, sys
from uavfog.cli import main
try:
    code = main({argv!r})
except SystemExit as exc:
    code = exc.code
print(json.dumps({{"code": code, "modules": sorted({{m.split(".")[0] for m in sys.modules}})}}))
"""


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["mission", "--help"]])
def test_help_and_version_import_no_heavy_package(argv):
    proc = subprocess.run([sys.executable, "-c", IMPORTED_AFTER.format(argv=argv)], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["code"] == 0
    assert sorted(set(out["modules"]) & set(HEAVY)) == []


@njit
def _inner(a, i):  # pragma: no cover - compiled
    return a[i] * 2.0 + 1.0


@njit(error_model="numpy")
def _outer(a):  # pragma: no cover - compiled
    total = 0.0
    for i in range(a.shape[0]):
        total += _inner(a, i)
    return total


LAZY_OUTER, LAZY_INNER = _outer, _inner


def test_kernel_built_on_first_use_matches_the_python_loop():
    """The first call builds both kernels (the callee first, so numba compiles the call),
    puts the dispatchers in the module in place of the stand-ins and gives the loop's float."""
    from numba.core.dispatcher import Dispatcher

    a = np.random.default_rng(3).normal(size=17)
    expected = 0.0
    for x in a:
        expected += x * 2.0 + 1.0
    assert isinstance(LAZY_OUTER, Kernel) and isinstance(LAZY_INNER, Kernel)
    assert LAZY_OUTER(a) == expected
    assert isinstance(_outer, Dispatcher) and isinstance(_inner, Dispatcher)
    assert LAZY_OUTER.signatures and _inner.signatures  # compiled, not run as Python


@njit
def _called_by_plain_numba(x):  # pragma: no cover - compiled
    return x * 3.0 - 1.0


def test_a_plain_numba_kernel_can_call_a_kernel_built_on_first_use():
    """numba types a ``Kernel`` global through its dispatcher (``_numba_type_``), so a kernel
    decorated with numba's own ``njit`` may call one."""
    import numba

    stand_in = _called_by_plain_numba

    @numba.njit
    def plain(x):
        return stand_in(x) + 0.5

    assert plain(2.0) == 5.5
