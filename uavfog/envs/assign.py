"""``uavfog/Assign-v0``: the sites of one batch (docs/envs.md, docs/model.md sections 4-5).

An episode is one step: the observation lists the batch's tasks (padded to ``max_tasks``
rows with a validity column, flattened row by row), the action gives every task's site
(``MD = 0``, ``UAV = 1``, ``DC = 2``; one entry per row, entries of padding rows are
ignored; an action outside the space raises, ``uavfog.envs.rules``), and the continuous
variables are completed by a fixed rule (``completion``):

- ``closed_form`` (default, fast): the NLP's deterministic starting points
  (``formulations.assignment.nlp.start_points``: maximal powers, the per-task optimal
  frequencies of ``formulations.assignment.percell`` scaled into the UAV's CPU budget,
  channels split in proportion to ``sqrt(s + o)`` and equally, both clipped and scaled into
  the channel budget); the cheaper of the two by the model;
- ``nlp``: IPOPT at the fixed sites (``formulations.assignment.nlp.polish_report``), slower
  and at least as good.

The decision is re-evaluated by the model (``formulations.core.result.certified``). A site
the links forbid, or more UAV or offloaded tasks than the budgets admit, makes it
infeasible: it is not executed, the batch runs all-local (always feasible, docs/model.md
section 5) and the reward is ``-S`` of that fallback. ``info`` carries the decision, its
feasibility, ``S`` and, with ``certificate``, ``best``'s certified lower bound on ``S*`` and
its objective at the same position (computed once per scenario and position).
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from formulations import request as requests
from formulations.assignment import nlp
from formulations.core.errors import InputError
from formulations.core.feasibility import allowed_sites
from formulations.core.model import MD, Decision, evaluate, links
from formulations.core.result import certified
from formulations.core.scenario import preset_params
from formulations.mission.search import certified_objective
from uavfog.envs.rules import UavfogEnv, check_render_mode, checked_count
from uavfog.envs.world import Caches, episode_scenario, scenario_spec

COMPLETIONS = ("closed_form", "nlp")
POSITIONS = ("start", "random")
#: Observation columns of a task row (docs/envs.md).
FEATURES = ("valid", "s", "o", "c", "distance", "can_offload", "los", "eps")
CERTIFIED = "best"


def default_max_tasks(preset: str, overrides: dict | None) -> int:
    """``ceil(K lam + 5 sqrt(K lam))``, at least 1: room for all but a negligible share of
    the preset's batches (Poisson task counts)."""
    p = preset_params(preset, overrides)
    mean = p.K * p.lam
    return max(1, math.ceil(mean + 5.0 * math.sqrt(mean)))


class AssignEnv(UavfogEnv):
    """The one-batch assignment environment (module doc; docs/envs.md). ``reset(options=...)``
    may change the scenario options as for ``Stop-v0`` (the batch must still fit ``max_tasks``)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(self, *, preset: str = "small", overrides: dict | None = None, link_model: str | None = None,
                 md_layout: str | None = None, flight_model: str | None = None, max_tasks: int | None = None,
                 position: str = "start", completion: str = "closed_form", certificate: bool = True,
                 solver_seed: int = 0, render_mode: str | None = None):
        if completion not in COMPLETIONS:
            raise InputError(f"completion: must be one of {COMPLETIONS}, got {completion!r}")
        if position not in POSITIONS:
            raise InputError(f"position: must be one of {POSITIONS}, got {position!r}")
        check_render_mode(render_mode, self.metadata["render_modes"])
        self._base = {"preset": preset, "overrides": overrides, "link_model": link_model, "md_layout": md_layout,
                      "flight_model": flight_model}
        self.max_tasks = (checked_count("max_tasks", max_tasks, 1) if max_tasks is not None
                          else default_max_tasks(*scenario_spec(self._base, None)))
        self.position, self.completion, self.certificate = position, completion, certificate
        self.solver_seed, self.render_mode = solver_seed, render_mode
        self.caches = Caches()
        self.observation_space = spaces.Box(0.0, 1.0, shape=(self.max_tasks * len(FEATURES),), dtype=np.float32)
        self.action_space = spaces.MultiDiscrete(np.full(self.max_tasks, 3))
        self.scenario = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        scenario = episode_scenario(self.np_random, self._base, options, max_tasks=self.max_tasks)
        if not 0 < scenario.n_tasks <= self.max_tasks:
            raise InputError(f"scenario: the batch has {scenario.n_tasks} tasks; Assign-v0 takes 1..{self.max_tasks}")
        self.scenario = scenario
        self._cache = self.caches.get(scenario)
        self.q = self._draw_position()
        self.link = links(scenario, self.q)
        return self._observation(), {"action_mask": self.action_mask()}

    def _draw_position(self) -> np.ndarray:
        """``q0`` (``start``) or the centre of a free cell drawn uniformly (``random``)."""
        scen = self.scenario
        if self.position == "start":
            return scen.uav_start.copy()
        free = np.argwhere(~scen.grid.blocked)
        return scen.grid.centre(free[int(self.np_random.integers(len(free)))])

    def _observation(self) -> np.ndarray:
        """(max_tasks * 8,): the task rows of docs/envs.md, row by row (entry ``8 i + f``)."""
        scen, link, p = self.scenario, self.link, self.scenario.params
        n, j = scen.n_tasks, scen.task_md
        obs = np.zeros((self.max_tasks, len(FEATURES)), dtype=np.float32)
        obs[:n, 0] = 1.0
        obs[:n, 1] = scen.s / (scen.s + p.s_mean)
        obs[:n, 2] = scen.o / (scen.o + p.o_mean)
        obs[:n, 3] = scen.c / (scen.c + p.cycles_per_bit * p.s_mean)
        obs[:n, 4] = np.minimum(link.distance[j] / p.R_comm, 1.0)
        obs[:n, 5] = link.can_offload[j]
        obs[:n, 6] = link.los[j]
        obs[:n, 7] = min(p.eps / p.eps_max, 1.0) if p.eps_max > 0 else 0.0
        return obs.reshape(-1)

    def action_mask(self) -> np.ndarray:
        """(max_tasks, 3) int8: the sites the links allow per task (padding rows: MD only)."""
        mask = np.zeros((self.max_tasks, 3), dtype=np.int8)
        mask[:, MD] = 1
        mask[:self.scenario.n_tasks] = allowed_sites(self.scenario, self.link)
        return mask

    def step(self, action):
        scen, link = self.scenario, self.link
        site = self.checked(action)[:scen.n_tasks]
        decision = self.complete(site)
        S, feasible = certified(scen, decision, link)
        executed = decision if feasible else self.complete(np.full(scen.n_tasks, MD))
        S_run = S if feasible else certified(scen, executed, link)[0]
        info = {"action_mask": self.action_mask(), "decision": decision.to_json(), "feasible": feasible,
                "S": float(S_run), "S_decision": float(S), "at": self.q.copy(),
                "scenario_seed": -1 if scen.seed is None else int(scen.seed)}
        if self.certificate:
            info.update(self.certificate_info(S_run))
        return self._observation(), -float(S_run), True, False, info

    def complete(self, site: np.ndarray) -> Decision:
        """The continuous variables for fixed sites by the ``completion`` rule (module doc)."""
        scen, link = self.scenario, self.link
        if self.completion == "nlp":
            return nlp.polish_report(scen, site, link, rng=self.solver_seed).decision
        starts = nlp.start_points(scen, site, link, np.random.default_rng(0), 0)
        ev = evaluate(scen, Decision.stack(starts), link=link)
        return starts[int(np.argmin(np.where(ev.feasible, ev.objective, np.inf)))]

    def certificate_info(self, S: float) -> dict:
        """``best`` at this position: its certified ``lower_bound`` on ``S*``, its objective
        ``S_best`` (re-evaluated) and the gaps of ``S`` to both (cached per position)."""
        key = (CERTIFIED, tuple(self.q.tolist()))
        if key not in self._cache.solves:
            res = requests.solve(requests.resolve_solve(self.scenario, CERTIFIED, at=self.q, seed=self.solver_seed))
            self._cache.solves[key] = (float(res.lower_bound), float(certified_objective(self.scenario, res, self.q)))
        lb, best = self._cache.solves[key]
        return {"lower_bound": lb, "S_best": best, "gap": float(S / best - 1.0) if best > 0 else float(S - best),
                "certified_gap": float(S / lb - 1.0) if lb > 0 else float(S - lb)}

    def render(self):
        if self.render_mode != "rgb_array" or self.scenario is None:
            return None
        from uavfog.envs.render import draw_mission

        return draw_mission(self.scenario, self.q[None, :])
