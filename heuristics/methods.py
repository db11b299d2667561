"""The paper's heuristics as registered methods (docs/architecture.md "The registry"):
RAN, GA, PSO (Algorithm 1) and CA for assignment, ACO (Algorithm 2) and OMPL's planners,
and the paper's missions made of them.

Importing this module registers ``SPECS``: ``compare``, ``uavfog.api`` and ``uavfog.envs``
import it, so the command line, the library API, the sweeps and the environments know them
in any source tree. The entry-point group ``uavfog.methods`` that every plug-in uses names
it too (this distribution declares it in ``pyproject.toml``), so an installed uavfog gives
them to code that imports ``formulations`` alone. ``formulations`` names no heuristic: its
registry holds its own methods and this package adds its own. It also registers the
paper's combinations (docs/model.md section 8): ``ca`` (straight path, CA, its end),
``tdo`` (straight path, CA, the stop search: the paper's TDO, the default mission) and
``aco`` (ACO path, CA, the stop search).
"""

from __future__ import annotations

from formulations.mission.request import STRAIGHT, MissionSpec, register_combination
from formulations.registry import MethodSpec, register


def _spec(name: str, kind: str, module: str, settings: str, *capabilities: str, summary: str) -> MethodSpec:
    return MethodSpec(name=name, kind=kind, module=f"heuristics.{module}", settings=settings,
                      capabilities=frozenset(capabilities), summary=summary)


SPECS = (
    _spec("ran", "assignment", "assignment.ran", "RanSettings", "stochastic", "paper", "fleet",
          summary="random sites, channels, powers, frequencies (paper RAN)"),
    _spec("ga", "assignment", "assignment.ga", "GaSettings", "stochastic", "paper", "fleet",
          summary="genetic algorithm, random channels (paper GA)"),
    _spec("pso", "assignment", "assignment.pso", "PsoSettings", "stochastic", "paper", "replay", "fleet",
          summary="particle swarm, random channels (paper Algorithm 1)"),
    _spec("ca", "assignment", "assignment.ca", "CaSettings", "stochastic", "paper", "replay", "fleet",
          summary="PSO with the Gamma channel rule (paper CA)"),
    _spec("aco", "planner", "paths.aco", "AcoSettings", "stochastic", "paper",
          summary="ant colony on the grid, objective R (paper Algorithm 2)"),
    _spec("ompl", "planner", "paths.ompl", "OmplSettings", "stochastic",
          summary="OMPL grid-free planners (BIT*, RRT*, Informed RRT*)"),
)

for _spec_ in SPECS:
    register(_spec_)

#: The assignment method of the paper's missions.
PAPER_ASSIGN = "ca"

register_combination("ca", MissionSpec(planner=STRAIGHT, assign=PAPER_ASSIGN, stop="end"))
register_combination("tdo", MissionSpec(planner=STRAIGHT, assign=PAPER_ASSIGN, stop="search"), default=True)
register_combination("aco", MissionSpec(planner="aco", assign=PAPER_ASSIGN, stop="search"))
