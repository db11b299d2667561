"""uavfog: the front door over ``formulations`` (model, exact and certified solvers),
``heuristics`` (the paper's algorithms) and ``compare`` (CLI, sweeps, figures).

    import uavfog
    scen = uavfog.scenario("small", seed=1)
    res = uavfog.solve(scen, "pso", options={"n_particles": 20}, seed=1)   # a SolveResult
    uavfog.evaluate(scen, res).objective == res.objective

The functions (``uavfog.api``) are the ones behind the CLI's subcommands
(``formulations.request``, ``formulations.mission.request``), so a call and its command give the same answer for the same seed
(docs/interface.md "Python API"). Importing uavfog first checks that ``formulations``,
``heuristics`` and ``compare`` are its own packages (``uavfog._install``): a foreign
package of one of those names raises ``InstallError`` with one line naming the
distribution that owns it and the fix.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from uavfog._install import InstallError, require_sound_install

require_sound_install()

from formulations.core.version import version as _version  # noqa: E402 (after the install check)

__version__ = _version()

#: The functions of ``uavfog.api``, imported on first use (``import uavfog`` stays instant).
API = ("scenario", "solve", "plan", "mission", "stream", "evaluate", "methods")
__all__ = ["InstallError", "__version__", *API]

if TYPE_CHECKING:
    from uavfog.api import evaluate, methods, mission, plan, scenario, solve, stream  # noqa: F401


def __getattr__(name: str):
    if name in API:
        return getattr(importlib.import_module("uavfog.api"), name)
    raise AttributeError(f"module 'uavfog' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(API))
