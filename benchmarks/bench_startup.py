"""Benchmark what a command costs before it does its work: the start-up of the ``uavfog``
console script and the first compilation of the kernels.

Start-up: ``uavfog --help``, ``uavfog --version`` and a trivial ``uavfog scenario`` (the
``small`` preset written to a temporary file), each as a whole process, ``--repeats`` times:
median and minimum wall seconds, median CPU seconds (user + system of the child,
``resource.getrusage``), next to the named peers measured in the same run: the bare
interpreter (``python -c pass``) and ``python -c "import numpy"`` (every command needs numpy),
with each command's ratio to the interpreter. Twice: with the environment as it is and
with Python's bytecode cached (``PYTHONPYCACHEPREFIX`` a temporary folder, one untimed run
first; what a regular install has: pip compiles the package's bytecode, while an editable
install under ``PYTHONDONTWRITEBYTECODE=1`` compiles every module from source on every
start). Also lists the heavy packages a ``--help``
process has imported (none is expected: solvers, numba, scipy, matplotlib load where they
are used).

``--warm``: ``uavfog cache --warm`` cold, in a fresh cache folder (``UAVFOG_CACHE_DIR`` a
temporary folder, ``NUMBA_CACHE_DIR`` unset): wall and CPU seconds and the per-workload
seconds it reports, then the same command again with every kernel cached (the peer).
``--compile-times``: in another fresh cache folder, the warm-up's workloads one after the
other in one process with numba's compile events recorded: seconds per compiled kernel
(inclusive of the kernels it calls and compiles first), the largest first.

Every line carries the load average. Run: ``python benchmarks/bench_startup.py [--repeats 7]
[--warm] [--compile-times]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HEAVY = ("numba", "llvmlite", "scipy", "cvxpy", "casadi", "pyscipopt", "highspy", "ompl", "matplotlib",
         "networkx", "gymnasium", "sqlite3", "tqdm")

LIST_MODULES = f"""
import sys
from uavfog.cli import main
try:
    main(["--help"])
except SystemExit:
    pass
print(sorted({{m.split(".")[0] for m in sys.modules}} & set({HEAVY!r})), file=sys.stderr)
"""

COMPILE_TIMES = """
import json, sys, time
import numba.core.event as ev
from compare import kernels
seconds, started = {}, []
class Timer(ev.Listener):
    def on_start(self, event):
        started.append(time.perf_counter())
    def on_end(self, event):
        name = event.data["dispatcher"].py_func
        key = f"{name.__module__}.{name.__qualname__}"
        seconds[key] = seconds.get(key, 0.0) + time.perf_counter() - started.pop()
ev.register("numba:compile", Timer())
for name in sorted(kernels.WORKLOADS):
    kernels.WORKLOADS[name]()
print(json.dumps(seconds))
"""


def load() -> str:
    return "load %.2f %.2f %.2f" % os.getloadavg()


def uavfog_command() -> list[str]:
    """The console script beside this interpreter, else ``python -m uavfog``."""
    script = Path(sys.executable).with_name("uavfog")
    return [str(script)] if script.exists() else [sys.executable, "-m", "uavfog"]


def timed(argv: list[str], env: dict | None = None) -> tuple[float, float, subprocess.CompletedProcess]:
    """Wall and CPU seconds (user + system) of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return wall, cpu, proc


def bytecode_env(folder: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "PYTHONPYCACHEPREFIX": folder}


def start_up(repeats: int, env: dict, label: str) -> None:
    out = tempfile.mkdtemp(prefix="uavfog-bench-")
    cases = {
        "python -c pass (peer)": [sys.executable, "-c", "pass"],
        "python -c 'import numpy' (peer)": [sys.executable, "-c", "import numpy"],
        "uavfog --help": uavfog_command() + ["--help"],
        "uavfog --version": uavfog_command() + ["--version"],
        "uavfog scenario --preset small": uavfog_command() + ["scenario", "--preset", "small", "--seed", "1",
                                                              "--out", os.path.join(out, "s.json")],
    }
    print(f"start-up, {label}, {repeats} runs each ({load()})")
    print("| command | median wall s | min wall s | median CPU s | x interpreter (median wall) |")
    print("|---|---|---|---|---|")
    base = None
    for name, argv in cases.items():
        timed(argv, env)  # untimed: fills the bytecode cache where there is one
        walls, cpus = zip(*(timed(argv, env)[:2] for _ in range(repeats)))
        med = statistics.median(walls)
        base = med if base is None else base
        print(f"| {name} | {med:.3f} | {min(walls):.3f} | {statistics.median(cpus):.3f} | {med / base:.1f} |", flush=True)
    shutil.rmtree(out, ignore_errors=True)
    proc = subprocess.run([sys.executable, "-c", LIST_MODULES], capture_output=True, text=True)
    print(f"heavy packages imported by --help: {proc.stderr.strip().splitlines()[-1]} ({load()})")


def fresh_cache_env(folder: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    return {**env, "UAVFOG_CACHE_DIR": folder}


def warm() -> None:
    folder = tempfile.mkdtemp(prefix="uavfog-cache-")
    env = fresh_cache_env(folder)
    argv = uavfog_command() + ["cache", "--warm", "--json"]
    for label in ("cold (fresh cache folder)", "again (every kernel cached, peer)"):
        print(f"uavfog cache --warm {label}: {load()}", flush=True)
        wall, cpu, proc = timed(argv, env)
        workloads = json.loads(proc.stdout).get("warm_s", {})
        per = ", ".join(f"{k} {v:.1f} s" for k, v in sorted(workloads.items()))
        print(f"  {wall:.1f} s wall, {cpu:.1f} s CPU; workloads: {per} ({load()})", flush=True)
    shutil.rmtree(folder, ignore_errors=True)


def compile_times(top: int = 25) -> None:
    folder = tempfile.mkdtemp(prefix="uavfog-cache-")
    print(f"compile times, workloads in one process, fresh cache ({load()})", flush=True)
    wall, cpu, proc = timed([sys.executable, "-c", COMPILE_TIMES], fresh_cache_env(folder))
    seconds = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"  {wall:.1f} s wall, {cpu:.1f} s CPU, {len(seconds)} kernels compiled ({load()})")
    print("| kernel | compile s (inclusive) |")
    print("|---|---|")
    for name, s in sorted(seconds.items(), key=lambda kv: -kv[1])[:top]:
        print(f"| {name} | {s:.2f} |")
    shutil.rmtree(folder, ignore_errors=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description="start-up and first-compilation times of the uavfog command")
    ap.add_argument("--repeats", type=int, default=7, help="runs of each start-up command")
    ap.add_argument("--warm", action="store_true", help="also time `uavfog cache --warm` cold and warm")
    ap.add_argument("--compile-times", action="store_true", help="also list numba's compile seconds per kernel")
    args = ap.parse_args(argv)
    start_up(args.repeats, dict(os.environ), "environment as is")
    with tempfile.TemporaryDirectory(prefix="uavfog-pyc-") as folder:
        start_up(args.repeats, bytecode_env(folder), "bytecode cached")
    if args.warm:
        warm()
    if args.compile_times:
        compile_times()


if __name__ == "__main__":
    main()
