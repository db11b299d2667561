"""The model: the ONLY place where uavfog computes costs (docs/model.md sections 3-6).

Every cost of the project comes from here: link gains and rates, task delay and energy,
the batch cost S(q), constraint violations, and the trajectory value R. The formulas of
a task's delay and energy and of the rate are the cost table ``formulations.core.costs``
(shared with the NLP's symbolic build); the link models are the objects of
``formulations.core.links``. Evaluation is
vectorized over tasks and over an optional leading population axis of candidate
decisions, so a heuristic scores a whole swarm in one call. The hot paths of integer-site
decisions (the chosen cost rows, the constraint amounts, ``any_task_of_md``) are compiled
kernels that repeat the cost table's numpy expressions operation for operation (rates
through numpy's ``log1p``), so they give numpy's floats: the tests check them against the
full table (``site_costs``, which evaluates ``formulations.core.costs`` with numpy), so a
formula changed in the table and not in a kernel fails them.

Conventions
-----------
- Sites are integers ``MD = 0``, ``UAV = 1``, ``DC = 2`` (``SITES`` names them). A
  decision's ``site`` is either integer sites ``(..., n)`` or, for the ``partial``
  variant (docs/model.md section 5), fractions ``(..., n, 3)`` summing to 1. Integer sites are
  turned into one-hot fractions, so both variants are evaluated by the same code.
- ``p_md`` and ``f_md`` are per MD ``(..., K)``; ``channels``, ``p_uav`` and ``f_uav`` are per
  task ``(..., n)``. An entry that the chosen site does not use is ignored (docs/interface.md):
  it is neither costed nor bound-checked. In the ``partial`` variant an entry is used when
  the fraction that needs it is positive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import cached_property, lru_cache, wraps

import numpy as np

from formulations.core import costs
from formulations.core.costs import shannon_rate
from formulations.core.errors import InputError
from formulations.core.grid import Grid
from formulations.core.jit import njit
from formulations.core.links import free_space_gain, link_model
from formulations.core.ranges import is_number

SITES = ("MD", "UAV", "DC")
MD, UAV, DC = 0, 1, 2
FLIGHT_MODELS = ("paper", "rotary")
MD_LAYOUTS = ("uniform", "clustered")

def fleet_sites(k) -> tuple[np.ndarray, np.ndarray]:
    """Site codes and UAV indices of the heuristics' ``2U + 1`` sites ``k`` (docs/model.md
    section 12): ``0`` MD, ``1 + 2u`` UAV u, ``2 + 2u`` the DC via UAV u (one UAV: the site
    codes themselves, UAV 0, ``zero_uavs``); a local task's UAV is 0."""
    k = np.asarray(k, dtype=np.int64)
    if k.size and np.maximum.reduce(k.view(np.uint64), axis=None) <= DC:  # one UAV's codes 0..2 (a negative one is a large uint64): the sites themselves
        return k, zero_uavs(k.shape)
    site = np.where(k <= 0, MD, np.where(k % 2 == 1, UAV, DC))
    return site, np.where(k <= 0, 0, (k - 1) // 2)


def fleet_site_index(site, uav) -> np.ndarray:
    """The inverse of ``fleet_sites``: ``0`` for a local task, ``1 + 2 uav`` on a UAV, ``2 + 2 uav`` via it."""
    site = np.asarray(site, dtype=np.int64)
    return np.where(site == MD, 0, 2 * np.asarray(uav, dtype=np.int64) + site)


def per_params(fn):
    """``fn(p, *args)`` of a parameter set ``p`` (``Params``, frozen) computed once and kept in
    ``p`` itself, keyed by ``fn`` and ``args``: the model's constant arrays of one parameter set
    without hashing its ~50 fields at every call (as an ``lru_cache`` keyed by ``p`` does). The
    values must be read-only (they are shared); ``replace``/``with_`` give a fresh set."""
    name = f"{fn.__module__}.{fn.__qualname__}"

    @wraps(fn)
    def cached(p, *args):
        store = p.__dict__.get("_per_params")
        if store is None:
            store = p.__dict__["_per_params"] = {}
        key = (name,) + args
        value = store.get(key)
        if value is None:
            value = store[key] = fn(p, *args)
        return value

    return cached


@lru_cache(maxsize=64)
def zero_uavs(shape: tuple) -> np.ndarray:
    """Every task served by UAV 0: one read-only int64 array of zeros per ``shape``, shared
    (the ``uav`` of every one-UAV decision of that shape, so one UAV allocates no index per
    candidate and the kernels' ``as_rows`` take it as it is)."""
    z = np.zeros(shape, dtype=np.int64)
    z.setflags(write=False)
    return z


#: Site fractions of integer sites -1..3 (row = site + 1): an out-of-range site gets none.
_ONE_HOT = np.vstack([np.zeros(3), np.eye(3), np.zeros(3)])
_ONE_HOT.setflags(write=False)

#: Constraints on a sum (amount arrays with a trailing axis of length 1, named without index).
BUDGETS = ("channel_budget", "uav_cpu_budget")

#: Relative tolerance of every bound and budget check.
TOL = 1e-9


#: The effective mass ``M`` (kg), the default of ``Params.M`` and so of both presets:
#: break-even calibration of docs/model.md section 7 by ``scripts/calibrate_mass.py``, run
#: 2026-12-16 over paper seeds 0..199 with the exact method at the start and at the target
#: of the straight path: median G = S*(q(0)) - S*(q(T_end)) = 2.60875 / median
#: eps T_end 0.5 L v_max^2 = 12101.4, bootstrap 90 % interval [1.702e-4, 2.491e-4] kg;
#: 1.17e4 batches per flight under rotary. (The earlier rule, median flight energy =
#: median all-local cost, gave 0.00428403.)
CALIBRATED_M = 0.000215574


@dataclass(frozen=True, kw_only=True)
class Params:
    """Every constant of docs/model.md; defaults are the ``paper`` preset (docs/model.md section 10).

    Units are SI: m, s, J, W, Hz, bit, cycle. ``N_o_min``/``N_o_max`` and ``eps_min``/
    ``eps_max`` are generation ranges; ``eps`` is the weight drawn for this scenario.
    """

    S: float = 10000.0
    G: int = 100
    h: float = 50.0
    K: int = 50
    n_uav: int = 1
    N_c: float = 40.0
    B: float = 1e6
    N0_dBm_Hz: float = -174.0
    beta0: float = 1e-5
    R_comm: float = 3000.0
    link_model: str = "distance"
    nlos_loss_dB: float = 20.0
    p_md_min: float = 0.030
    p_md_max: float = 0.070
    p_uav_min: float = 0.040
    p_uav_max: float = 0.080
    f_md_min: float = 0.5e9
    f_md_max: float = 2.0e9
    f_uav_min: float = 1.0e9
    f_uav_max: float = 2.0e9
    F_U: float = 10.0e9
    f_dc: float = 10.0e9
    kappa_md: float = 1e-27
    kappa_uav: float = 1e-28
    R_b: float = 2e6
    P_b: float = 1.0
    C_min: float = 0.05
    C_max: float = 2.50
    lam: float = 0.7
    s_mean: float = 1e6
    o_mean: float = 1e5
    cycles_per_bit: float = 1000.0
    N_o_min: int = 2000
    N_o_max: int = 3000
    md_layout: str = "uniform"
    cluster_parents: int = 3
    cluster_sigma: float = 500.0
    eps_min: float = 0.05
    eps_max: float = 1.00
    v_max: float = 10.0
    L: float = 0.1
    M: float = CALIBRATED_M
    flight_model: str = "paper"
    P0: float = 79.86
    P_i: float = 88.63
    U_tip: float = 120.0
    v0_hover: float = 4.03
    d0: float = 0.6
    rho_air: float = 1.225
    rotor_solidity: float = 0.05
    rotor_area: float = 0.503
    epoch_s: float | None = None
    phi: float = 2.0
    eps: float = 0.5

    @property
    def a(self) -> float:
        """Cell side ``a = S / G`` (docs/model.md section 1)."""
        return self.S / self.G

    @property
    def N0(self) -> float:
        """Noise density in W/Hz: ``10^((N0_dBm_Hz - 30) / 10)``."""
        return 10.0 ** ((self.N0_dBm_Hz - 30.0) / 10.0)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    def with_(self, **changes) -> "Params":
        return replace(self, **changes)

    def __getstate__(self) -> dict:
        """The fields only: the constants ``per_params`` keeps in the set are computed again
        where it is unpickled or copied (read-only there too)."""
        return {k: v for k, v in self.__dict__.items() if k != "_per_params"}


@dataclass(frozen=True, eq=False)
class Scenario:
    """One batch in one world (docs/model.md sections 1-2, 11).

    ``mds`` (K, 2) and ``uav_start`` (2,) in metres; tasks as parallel arrays: ``task_md``
    (n,) the MD index of each task, ``s`` input bits, ``o`` output bits, ``c`` cycles.
    ``uav_starts`` (U, 2), ``U = params.n_uav``: the fleet's starts, the first equal to
    ``uav_start`` (None: ``uav_start`` alone, for U = 1; with one UAV it is always
    ``uav_start``, so ``dataclasses.replace`` of ``uav_start`` moves it too).
    """

    params: Params
    grid: Grid
    mds: np.ndarray
    uav_start: np.ndarray
    task_md: np.ndarray
    s: np.ndarray
    o: np.ndarray
    c: np.ndarray
    preset: str = "custom"
    seed: int | None = None
    uav_starts: np.ndarray | None = None

    def __post_init__(self):
        if self.uav_starts is None or (self.params.n_uav == 1 and np.shape(self.uav_starts) == (1, 2)):
            object.__setattr__(self, "uav_starts", np.reshape(self.uav_start, (1, 2)))
        for name, dtype in (("mds", float), ("uav_start", float), ("uav_starts", float), ("task_md", np.int64),
                            ("s", float), ("o", float), ("c", float)):
            arr = np.array(getattr(self, name), dtype=dtype)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.uav_starts.shape != (self.params.n_uav, 2) or not np.array_equal(self.uav_starts[0], self.uav_start):
            raise ValueError(f"Scenario: uav_starts must be {self.params.n_uav} points (params.n_uav), the first "
                             f"uav_start, got shape {self.uav_starts.shape}")

    @property
    def n_uav(self) -> int:
        """The fleet's size U (docs/model.md section 12)."""
        return self.params.n_uav

    @property
    def n_tasks(self) -> int:
        return len(self.task_md)

    @property
    def K(self) -> int:
        return len(self.mds)


@dataclass(frozen=True, eq=False)
class Decision:
    """A decision, or a population of them (leading axes ``...``).

    ``site``: (..., n) integers in {MD, UAV, DC} or (..., n, 3) fractions (``partial``);
    ``channels``, ``p_uav``, ``f_uav``: (..., n); ``p_md``, ``f_md``: (..., K); ``uav``:
    (..., n) integers, the UAV that serves each task (docs/model.md section 12; None: every
    task's is UAV 0, as for one UAV: the shared read-only ``zero_uavs``).
    """

    site: np.ndarray
    channels: np.ndarray
    p_md: np.ndarray
    f_md: np.ndarray
    p_uav: np.ndarray
    f_uav: np.ndarray
    uav: np.ndarray | None = None

    def __post_init__(self):
        for name in ("channels", "p_md", "f_md", "p_uav", "f_uav"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        partial = np.ndim(self.site) == self.channels.ndim + 1
        object.__setattr__(self, "site", np.asarray(self.site, dtype=float if partial else np.int64))
        tasks = self.site.shape[:-1] if partial else self.site.shape
        object.__setattr__(self, "uav", zero_uavs(tasks) if self.uav is None else np.asarray(self.uav, dtype=np.int64))

    @property
    def partial(self) -> bool:
        """True for the ``partial`` variant: sites are fractions (..., n, 3)."""
        return self.site.ndim == self.channels.ndim + 1

    @property
    def fractions(self) -> np.ndarray:
        """Site fractions (..., n, 3): one-hot for integer sites."""
        if self.partial:
            return np.asarray(self.site, dtype=float)
        return _ONE_HOT[np.clip(self.site, -1, 3) + 1]

    def __getitem__(self, index) -> "Decision":
        """The decision(s) at ``index`` of the population axis."""
        return Decision(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def to_json(self) -> dict:
        """docs/interface.md ``decision`` object (one decision, no population axis)."""
        site = [SITES[k] for k in self.site.tolist()] if not self.partial else self.site.tolist()
        return {
            "site": site,
            "channels": self.channels.tolist(),
            "p_md": self.p_md.tolist(),
            "f_md": self.f_md.tolist(),
            "p_uav": self.p_uav.tolist(),
            "f_uav": self.f_uav.tolist(),
            "uav": self.uav.tolist(),
        }

    def copy(self) -> "Decision":
        """The decision with its own writable copies of every array."""
        return Decision(**{f.name: np.array(getattr(self, f.name)) for f in fields(self)})

    @classmethod
    def stack(cls, decisions) -> "Decision":
        """A population from a sequence of single decisions."""
        decisions = list(decisions)
        return cls(**{f.name: np.stack([getattr(d, f.name) for d in decisions]) for f in fields(cls)})


#: The letters of a compact ``site`` string, one per task (the benchmark set's storage): ``M``
#: (MD), ``U`` (UAV), ``D`` (DC), in the order of ``SITES``.
SITE_LETTERS = "MUD"


def decision_from_json(obj, scenario: Scenario, *, source: str = "decision") -> Decision:
    """Parse and shape-check a docs/interface.md ``decision`` object (InputError, exit 2).

    Besides lists of the expected lengths it takes what MATLAB's and Octave's ``jsonencode``
    write for them: a single value where a list of one entry is expected (``site`` of one
    task, ``p_md`` of one MD, a one-task site given as its ``[x_MD, x_UAV, x_DC]`` row), and
    ``site`` as one string of ``SITE_LETTERS`` (the compact form of the benchmark set file).
    Numbers must be finite (an integer too large for a float is not)."""
    if not isinstance(obj, dict):
        raise InputError(f"{source}: decision: expected a JSON object")
    n, K = scenario.n_tasks, scenario.K
    expected = {"site": n, "channels": n, "p_md": K, "f_md": K, "p_uav": n, "f_uav": n}
    values = {}
    for key, length in expected.items():
        if key not in obj:
            raise InputError(f"{source}: decision.{key}: missing field")
        values[key] = _entries(obj[key], length, f"{source}: decision.{key}", row=3 if key == "site" else None)
    site = _sites(values.pop("site"), n, f"{source}: decision.site")
    arrays = {}
    for key, v in values.items():
        if not all(is_number(x) for x in v):
            raise InputError(f"{source}: decision.{key}: must hold numbers only")
        arrays[key] = _finite(v, f"{source}: decision.{key}")
    return Decision(site=site, uav=_uav_from_json(obj, scenario, source), **arrays)


def _uav_from_json(obj: dict, scenario: Scenario, source: str) -> np.ndarray | None:
    """A decision object's ``uav``: n integers (docs/model.md section 12; a single one for a
    one-task batch, as ``_entries`` reads), required for a fleet, optional (None: UAV 0) for
    one UAV; its range is the model's check (``uav[k]``)."""
    n, U = scenario.n_tasks, scenario.n_uav
    if "uav" not in obj:
        if U > 1:
            raise InputError(f"{source}: decision.uav: missing field (the fleet has n_uav = {U}: one UAV index per task)")
        return None
    v = _entries(obj["uav"], n, f"{source}: decision.uav")
    if not all(isinstance(x, int) and not isinstance(x, bool) for x in v):
        raise InputError(f"{source}: decision.uav: must hold integer UAV indices (0 to {U - 1})")
    try:
        return np.array(v, dtype=np.int64).reshape(n)
    except OverflowError:
        raise InputError(f"{source}: decision.uav: an index beyond 64 bits (the UAVs are 0 to {U - 1})") from None


def _entries(value, length: int, where: str, row: int | None = None) -> list:
    """``value`` as a list of ``length`` entries: a single value (or, with ``row``, a flat
    row of ``row`` numbers) stands for a list of one entry; a ``site`` string of
    ``SITE_LETTERS`` for one site per letter."""
    if row is not None and isinstance(value, str) and not (length == 1 and value in SITES):
        bad = sorted(set(value) - set(SITE_LETTERS))
        if bad or len(value) != length:
            raise InputError(f"{where}: a site string needs one letter of {SITE_LETTERS} per task ({length} tasks), "
                             f"got {len(value)} letters" + (f" including {bad[0]!r}" if bad else ""))
        return [SITES[SITE_LETTERS.index(c)] for c in value]
    if length == 1 and not isinstance(value, list):
        return [value]
    if length == 1 and row is not None and isinstance(value, list) and len(value) == row and all(map(is_number, value)):
        return [value]
    if not isinstance(value, list) or len(value) != length:
        raise InputError(f"{where}: must be a list of {length} entries")
    return value


def _sites(site: list, n: int, where: str) -> np.ndarray:
    """Integer sites (n,) from site names, or fractions (n, 3) from ``[x_MD, x_UAV, x_DC]`` rows."""
    if all(isinstance(x, str) for x in site):
        bad = [x for x in site if x not in SITES]
        if bad:
            raise InputError(f"{where}: unknown site {bad[0]!r} (expected MD, UAV or DC)")
        return np.array([SITES.index(x) for x in site], dtype=np.int64).reshape(n)
    if all(isinstance(x, list) and len(x) == 3 and all(is_number(y) for y in x) for x in site):
        return _finite(site, where).reshape(n, 3)
    raise InputError(f"{where}: must list 'MD'|'UAV'|'DC' or [x_MD, x_UAV, x_DC] fractions per task")


def _finite(values: list, where: str) -> np.ndarray:
    """JSON numbers as a float array; InputError unless every one is finite as a float."""
    try:
        arr = np.array(values, dtype=float)
    except OverflowError:
        arr = np.array([np.inf])
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{where}: must hold finite numbers")
    return arr


# ---------------------------------------------------------------------------------------
# Links (docs/model.md section 3)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Links:
    """The radio state of every MD seen from one UAV position ``q``, or from each UAV of a
    fleet at positions ``q`` (U, 2) (docs/model.md section 12).

    ``distance`` horizontal metres, ``gain`` the channel gain (after NLoS loss),
    ``can_offload`` whether MD j may offload at all, ``los`` whether the 2-D segment
    q-w_j stays clear of obstacle cells: each (K,) for one UAV, (U, K) for a fleet (row u
    seen from UAV u).
    """

    q: np.ndarray
    distance: np.ndarray
    gain: np.ndarray
    can_offload: np.ndarray
    los: np.ndarray

    @property
    def n_uav(self) -> int:
        """The UAVs seen: 1, or U for a fleet's links."""
        return 1 if self.q.ndim == 1 else len(self.q)

    @property
    def at(self) -> tuple:
        """The position(s) as plain floats: ``(x, y)``, or ``((x, y), ...)`` for a fleet."""
        return tuple(self.q.tolist()) if self.q.ndim == 1 else tuple(tuple(q) for q in self.q.tolist())

    def uav_gain(self) -> np.ndarray:
        """The gains with a UAV axis, (..., U, K) (one UAV: U = 1)."""
        return self.gain[..., None, :] if self.q.ndim == 1 else self.gain

    def uav_can(self) -> np.ndarray:
        """``can_offload`` as (U, K) bools (one UAV: U = 1)."""
        return np.asarray(self.can_offload, dtype=bool).reshape(self.n_uav, -1)

    @cached_property
    def can_rows(self) -> np.ndarray:
        """``uav_can()`` read-only (the kernels' input), computed once per links (the links'
        arrays are not changed in place)."""
        return read_only(np.ascontiguousarray(self.uav_can()))

    @cached_property
    def gain_blocks(self) -> np.ndarray:
        """``uav_gain()`` as read-only (rows, U, K) blocks (``as_blocks``), computed once per links."""
        return as_blocks(self.uav_gain())


def positions(scenario: Scenario, at=None) -> np.ndarray:
    """The UAV position(s) ``at`` as an array: (2,) for one UAV, (U, 2) for a fleet;
    None gives the start(s). A fleet needs one point per UAV (ValueError otherwise; the
    requests check and name it first, ``formulations.positions.positions``)."""
    if scenario.n_uav == 1:
        return np.asarray(scenario.uav_start if at is None else at, dtype=float).reshape(2)
    return np.asarray(scenario.uav_starts if at is None else at, dtype=float).reshape(scenario.n_uav, 2)


def links(scenario: Scenario, q=None) -> Links:
    """Links at UAV position q (docs/model.md section 3), or at each UAV of a fleet at its
    position ``q[u]`` (``positions``; default the starts).

    ``g_j = free_space_gain(d_j)``; MD j is in range iff ``d_j <= R_comm``; the link model
    ``params.link_model`` (``formulations.core.links``) then sets the gain and whether MD j
    may offload, using the exact line-of-sight test only when it asks for it.
    """
    q = positions(scenario, q)
    d, gain, can, los = link_table(scenario, q.reshape(-1, 2))
    if q.ndim == 2:
        return Links(q=q, distance=d, gain=gain, can_offload=can, los=los)
    return Links(q=q, distance=d[0], gain=gain[0], can_offload=can[0], los=los[0])


#: Most UAV-MD segments tested for line of sight in one call of ``link_table``.
LOS_CHUNK = 4096


def link_table(scenario: Scenario, qs) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``links`` at T positions qs (T, 2) at once: distance, gain, can_offload and los, each
    (T, K), row t the same values as ``links(scenario, qs[t])`` (elementwise formulas)."""
    p = scenario.params
    model = link_model(p.link_model)
    qs = np.asarray(qs, dtype=float).reshape(-1, 2)
    T, K = len(qs), scenario.K
    d = np.hypot(scenario.mds[None, :, 0] - qs[:, None, 0], scenario.mds[None, :, 1] - qs[:, None, 1])
    in_range = d <= p.R_comm * (1 + TOL)
    los = np.ones((T, K), dtype=bool)
    if model.needs_los and K:
        rows = max(1, LOS_CHUNK // K)
        for a in range(0, T, rows):
            q = qs[a:a + rows]
            start = np.repeat(q, K, axis=0)
            los[a:a + rows] = ~scenario.grid.segments_hit(start, np.tile(scenario.mds, (len(q), 1))).reshape(len(q), K)
    gain, can = model.apply(free_space_gain(p, d), in_range, los, p)
    return d, gain, can, los


def own_links(scenario: Scenario, qs) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """MD j's link seen from its own UAV position ``qs[j]`` (K, 2): distance, gain,
    can_offload and los, each (K,), entry j the same values as ``links(scenario, qs[j])``'s
    entry j (the diagonal of ``link_table``, in O(K))."""
    p = scenario.params
    model = link_model(p.link_model)
    qs = np.asarray(qs, dtype=float).reshape(-1, 2)
    d = np.hypot(scenario.mds[:, 0] - qs[:, 0], scenario.mds[:, 1] - qs[:, 1])
    in_range = d <= p.R_comm * (1 + TOL)
    los = np.ones(len(d), dtype=bool)
    if model.needs_los and len(d):
        los = ~scenario.grid.segments_hit(qs, scenario.mds)
    gain, can = model.apply(free_space_gain(p, d), in_range, los, p)
    return d, gain, can, los


def with_gains(link: Links, gain) -> Links:
    """One UAV's ``link`` with the gains ``gain`` (..., K) in place of its own; ``can_offload``
    and ``los`` kept.

    Leading axes of ``gain`` broadcast against a population's: ``evaluate(scenario, d,
    link=with_gains(link, G[:, None, :]))`` scores a population d (P, ...) at T gain vectors
    G (T, K) in one call, objective (T, P). The gains must be ones the link model could
    produce with this ``can_offload`` (formulations.mission: the slots of one range piece).
    """
    gain = np.asarray(gain, dtype=float)
    if gain.shape[-1:] != link.gain.shape:
        raise ValueError(f"with_gains: gain has {gain.shape[-1:]} MDs, the link {link.gain.shape}")
    return Links(q=link.q, distance=link.distance, gain=gain, can_offload=link.can_offload, los=link.los)


def rate(channels, power, gain, params: Params):
    """Shannon rate with C channels, ``costs.shannon_rate`` (docs/model.md section 3).

    Zero where ``C <= 0`` (the limit as C -> 0). Increasing in C and in p.
    """
    C = np.asarray(channels, dtype=float)
    positive = C > 0
    r = shannon_rate(np.where(positive, C, 1.0), np.asarray(power, dtype=float), np.asarray(gain, dtype=float), params)
    return np.where(positive, r, 0.0)


# ---------------------------------------------------------------------------------------
# Delay, energy and cost (docs/model.md sections 4-5)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SiteCosts:
    """Delay and energy of every task at every site, ``(..., n, 3)`` (docs/model.md section 4).

    Entries for a site whose variables are out of their domain (a zero frequency, zero
    channels) are ``inf`` or ``nan``; they only matter where that site is chosen, and
    ``evaluate`` reports a chosen one as an infinite cost.
    """

    delay: np.ndarray
    energy: np.ndarray


def site_costs(scenario: Scenario, decision: Decision, link: Links) -> SiteCosts:
    """Delay D and energy E of each task at MD, UAV and DC: the rows of the cost table
    ``formulations.core.costs`` (docs/model.md section 4) evaluated with numpy, with
    ``r = rate(C, p_j, g_j)`` and ``r^dl = rate(C, p^U, g_j)``, ``g_j`` seen from the task's
    UAV (``task_gain``).
    """
    rows = _site_rows(scenario, decision, link)
    delay = np.stack(np.broadcast_arrays(*(row[0] for row in rows)), axis=-1)
    energy = np.stack(np.broadcast_arrays(*(row[1] for row in rows)), axis=-1)
    return SiteCosts(delay=delay, energy=energy)


def _site_rows(scenario: Scenario, decision: Decision, link: Links) -> tuple:
    """The three rows ``(delay, energy)`` of ``site_costs`` (MD, UAV, DC), unstacked."""
    p = scenario.params
    j = scenario.task_md
    s, o, c = scenario.s, scenario.o, scenario.c
    with np.errstate(divide="ignore", invalid="ignore"):
        uav, dc = _offloaded_rows(s, o, c, decision.channels, decision.p_md[..., j], decision.p_uav, decision.f_uav,
                                  task_gain(link, decision.uav, j), p)
        return costs.md_cost(c, decision.f_md[..., j], p), uav, dc


def task_gain(link: Links, uav: np.ndarray, task_md: np.ndarray) -> np.ndarray:
    """(..., n): the gain of each task's MD seen from the task's UAV ``uav`` (..., n) (an index
    outside ``[0, U)`` reads the nearest UAV's: such a decision is infeasible, ``uav[k]``);
    one UAV's: ``link.gain[..., task_md]``."""
    gain = link.uav_gain()
    U, K = gain.shape[-2:]
    lead = np.broadcast_shapes(gain.shape[:-2], np.shape(uav)[:-1])
    flat = np.broadcast_to(gain.reshape(gain.shape[:-2] + (U * K,)), lead + (U * K,))
    index = np.broadcast_to(np.clip(uav, 0, U - 1) * K + task_md, lead + (len(task_md),))
    return np.take_along_axis(flat, index, axis=-1)


def _offloaded_rows(s, o, c, C, p_md, p_uav, f_uav, g, p: Params) -> tuple:
    """The UAV and DC rows ``(delay, energy)`` of the cost table, with ``r = rate(C, p_j, g_j)``
    and ``r^dl = rate(C, p^U, g_j)``, on arrays of tasks (any matching shapes)."""
    air = costs.radio(s, o, rate(C, p_md, g, p), rate(C, p_uav, g, p), p_md, p_uav)
    return costs.uav_cost(c, air, f_uav, p), costs.dc_cost(s, o, c, air, p)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The model's verdict on a decision or a population (leading axes ``...``).

    ``objective`` (...,) is ``S(q) = sum_ij [D_ij + eps E_ij]`` (docs/model.md section 4);
    ``delay``, ``energy``, ``cost`` (..., n) per task, weighted by the site fractions;
    ``amounts`` maps each named constraint to its violation amounts (..., m), relative to
    the bound's scale and 0 where satisfied; ``violation`` (...,) is their sum and
    ``feasible`` (...,) says that no amount exceeds ``TOL``. ``channels_used`` and
    ``cpu_used`` (..., U) are each UAV's budget use (``budget_use``).
    """

    objective: np.ndarray
    delay: np.ndarray
    energy: np.ndarray
    cost: np.ndarray
    amounts: dict
    violation: np.ndarray
    feasible: np.ndarray
    channels_used: np.ndarray
    cpu_used: np.ndarray

    def violations(self, index=()) -> list[str]:
        """Named violations of the decision at population ``index`` (``()`` for a single one)."""
        out = []
        for name, amount in self.amounts.items():
            a = np.asarray(amount[index]).reshape(-1)
            out.extend(constraint_label(name, k, len(a)) for k in np.flatnonzero(a > TOL))
        return out


def constraint_label(name: str, k: int, size: int) -> str:
    """The name of entry ``k`` of a constraint's ``size`` amounts: ``channels[3]``; a budget
    of one UAV unindexed (``channel_budget``), a fleet's by UAV (``channel_budget[1]``)."""
    return name if name in BUDGETS and size == 1 else f"{name}[{k}]"


#: Each bounded decision field: its unit and the ``Params`` fields of its bounds (docs/model.md section 4).
FIELD_BOUNDS = {"p_md": ("W", "p_md_min", "p_md_max"), "f_md": ("Hz", "f_md_min", "f_md_max"),
                "p_uav": ("W", "p_uav_min", "p_uav_max"), "f_uav": ("Hz", "f_uav_min", "f_uav_max")}

#: The scale factors of a value given in a prefixed unit instead of the SI one, and the prefix.
UNIT_SLIPS = {1e9: "G", 1e6: "M", 1e3: "k", 1e-3: "m", 1e-6: "u", 1e-9: "n"}


def unit_notes(scenario: Scenario, decision: Decision, ev: Evaluation, index=()) -> list[str]:
    """Words on violations that look like a unit slip: per field of ``FIELD_BOUNDS``, when its
    first violated entry (at population ``index``) lies in its bounds once multiplied by a
    factor of ``UNIT_SLIPS`` (a frequency in GHz, a power in mW), the unit it must be in.
    The verdict itself (amounts, feasibility, objective) is ``ev``'s, unchanged."""
    p = scenario.params
    notes = []
    for name, (unit, lo_name, hi_name) in FIELD_BOUNDS.items():
        violated = np.flatnonzero(np.asarray(ev.amounts[name][index]).reshape(-1) > TOL)
        if not len(violated):
            continue
        k = int(violated[0])
        value = float(np.asarray(getattr(decision, name)[index]).reshape(-1)[k])
        lo, hi = getattr(p, lo_name), getattr(p, hi_name)
        slip = next(((f, prefix) for f, prefix in UNIT_SLIPS.items() if lo <= value * f <= hi), None)
        if slip is not None:
            notes.append(f"{name} is in {unit}: {name}[{k}] = {value:g} is within [{lo:g}, {hi:g}] {unit} only "
                         f"times {slip[0]:g} (given in {slip[1]}{unit}?)")
    return notes


def evaluate(scenario: Scenario, decision: Decision, at=None, *, link: Links | None = None) -> Evaluation:
    """Evaluate a decision or a population at UAV position ``at`` (default: the start).

    Objective: ``S(q) = sum_ij sum_k x_ijk (D_ijk + eps E_ijk)`` with x the site fractions
    (one-hot for integer sites; docs/model.md sections 4-5). Constraints (docs/model.md sections 3-5):
    ``x`` one-hot or a distribution; ``p_j``, ``f_j`` in their bounds for every MD that uses
    them; ``C_ij`` in ``[C_min, C_max]``, ``p^U_ij`` in its bounds for offloaded tasks;
    ``f^U_ij`` in its bounds for UAV tasks; ``sum C <= N_c``; ``sum f^U <= F_U``; offloading
    only where the link allows it. A fleet (docs/model.md section 12; ``at`` (U, 2), default
    the starts): each task priced and linked from its UAV ``uav_i``, which must be one of the
    fleet's, the budgets per UAV. Pass ``link`` to reuse links computed at ``at``.
    """
    link = links(scenario, at) if link is None else link
    x = decision.fractions if decision.partial else None
    delay, energy, cost = task_costs(scenario, decision, link, x)
    masks = site_masks(decision, x)
    use = uav_budget_use(decision, scenario.n_uav, x, masks=masks)
    amounts = constraint_amounts(scenario, decision, link, x, use=use, masks=masks)
    stacked = np.concatenate(list(amounts.values()), axis=-1)
    violation = np.sum(stacked, axis=-1)
    feasible = ~np.any(stacked > TOL, axis=-1)
    objective = np.sum(cost, axis=-1)
    return Evaluation(
        objective=objective, delay=delay, energy=energy, cost=cost,
        amounts=amounts, violation=violation, feasible=feasible & np.isfinite(objective),
        channels_used=use[0], cpu_used=use[1],
    )


def scored_objective(scenario: Scenario, decision: Decision, link: Links) -> np.ndarray:
    """``evaluate``'s objective where it finds the decision feasible, inf elsewhere (the same
    floats): how the population heuristics score candidates. For integer sites at one
    position, the costs of ``_chosen_costs`` and one compiled pass (``_scored_rows``) that sums
    them in numpy's order and checks every constraint amount of ``constraint_amounts``
    against ``TOL`` without building them."""
    if decision.partial or link.uav_gain().ndim != 2:
        ev = evaluate(scenario, decision, link=link)
        return np.where(ev.feasible, ev.objective, np.inf)
    cost = _chosen_costs(scenario, decision, link)[2]
    lead, p = cost.shape[:-1], scenario.params
    rows = [lead_rows(v, lead) for v in (decision.site, decision.channels, decision.p_md, decision.f_md, decision.p_uav,
                                         decision.f_uav, decision.uav)]
    b = _amount_bounds(p)
    out = _scored_rows(as_rows(cost), *rows, read_only(scenario.task_md), link.can_rows, b)
    return out.reshape(lead)


@per_params
def _amount_bounds(p: Params) -> np.ndarray:
    """The bounds of ``_amount_rows`` (lo, hi of ``p_md``, ``f_md``, ``C``, ``p_uav``, ``f_uav``),
    then the budgets ``N_c``, ``F_U`` and ``TOL`` (read-only)."""
    b = np.array([p.p_md_min, p.p_md_max, p.f_md_min, p.f_md_max, p.C_min, p.C_max, p.p_uav_min, p.p_uav_max,
                  p.f_uav_min, p.f_uav_max, p.N_c, p.F_U, TOL], dtype=float)
    b.setflags(write=False)
    return b


@njit(cache=True)
def _scored_rows(cost, site, channels, p_md, f_md, p_uav, f_uav, uav, task_md, can_offload,
                 b):  # pragma: no cover - compiled
    """``scored_objective`` on rows (R, n | K): per row ``0 + sum cost`` (``pairwise_sum``),
    inf if it is not finite or some amount of ``constraint_amounts`` exceeds ``TOL`` (a site
    outside {MD, UAV, DC}; an interval amount of a used entry, ``_interval_amount_of``; an
    offloaded task whose UAV is not one of the fleet's or whose MD it cannot reach
    (``can_offload`` (U, K)); a UAV's budget ``max(sum - budget, 0) / budget``, its entries
    masked as ``per_uav_sum`` masks them, nan kept as numpy does)."""
    R, n = cost.shape
    K = p_md.shape[1]
    U = can_offload.shape[0]
    tol = b[12]
    out = np.empty(R)
    uploads, computes = np.empty(K, dtype=np.bool_), np.empty(K, dtype=np.bool_)
    used_C, used_f = np.empty(n), np.empty(n)
    for r in range(R):
        total = 0.0 + _row_sum(cost[r], n)
        bad = not np.isfinite(total)
        for k in range(K):
            uploads[k], computes[k] = False, False
        for i in range(n):
            s = site[r, i]
            if s < 0 or s > 2:
                bad = True
            if s == 1 or s == 2:
                uploads[task_md[i]] = True
                bad = bad or _interval_amount_of(channels[r, i], b[4], b[5]) > tol
                bad = bad or _interval_amount_of(p_uav[r, i], b[6], b[7]) > tol
                u = uav[r, i]
                bad = bad or u < 0 or u >= U or not can_offload[min(max(u, 0), U - 1), task_md[i]]
            if s == 1:
                bad = bad or _interval_amount_of(f_uav[r, i], b[8], b[9]) > tol
            if s == 0:
                computes[task_md[i]] = True
        for k in range(K):
            bad = bad or (uploads[k] and _interval_amount_of(p_md[r, k], b[0], b[1]) > tol)
            bad = bad or (computes[k] and _interval_amount_of(f_md[r, k], b[2], b[3]) > tol)
        for u in range(U):
            for i in range(n):
                s = site[r, i]
                mine = uav[r, i] == u
                used_C[i] = channels[r, i] if mine and (s == 1 or s == 2) else 0.0
                used_f[i] = f_uav[r, i] if mine and s == 1 else 0.0
            bad = bad or _budget_excess(_row_sum(used_C, n), b[10]) > tol or _budget_excess(_row_sum(used_f, n), b[11]) > tol
        out[r] = np.inf if bad else total
    return out


@njit(cache=True)
def pairwise_sum(a, lo, n):  # pragma: no cover - compiled
    """numpy's pairwise summation of ``a[lo:lo + n]`` (``_block_sum`` up to 128 entries, the
    sum of the two halves above, the first a multiple of 8 long): ``0.0 + pairwise_sum(a,
    0, len(a))`` is the float of ``np.sum(a)`` (numpy adds the pairwise sum to 0;
    ``tests/test_model.py``), so compiled sums keep numpy's floats. The halves are walked
    with an explicit stack (numba does not cache recursive functions)."""
    if n <= 128:
        return _block_sum(a, lo, n)
    seg_lo, seg_n, split = np.empty(128, np.int64), np.empty(128, np.int64), np.empty(128, np.bool_)
    sums = np.empty(128)
    top, n_sums = 1, 0
    seg_lo[0], seg_n[0], split[0] = lo, n, False
    while top:
        top -= 1
        s_lo, s_n = seg_lo[top], seg_n[top]
        if split[top]:  # both halves are summed: combine them
            n_sums -= 1
            sums[n_sums - 1] = sums[n_sums - 1] + sums[n_sums]
        elif s_n <= 128:
            sums[n_sums] = _block_sum(a, s_lo, s_n)
            n_sums += 1
        else:
            half = s_n // 2
            half -= half % 8
            seg_lo[top], seg_n[top], split[top] = s_lo, s_n, True
            seg_lo[top + 1], seg_n[top + 1], split[top + 1] = s_lo + half, s_n - half, False
            seg_lo[top + 2], seg_n[top + 2], split[top + 2] = s_lo, half, False
            top += 3
    return sums[0]


@njit(cache=True)
def _block_sum(a, lo, n):  # pragma: no cover - compiled
    """numpy's sum of at most 128 entries: in order below 8, else 8 running sums added as
    ``((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))``, then the rest in order."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - n % 8:
        r0, r1, r2, r3 = r0 + a[lo + i], r1 + a[lo + i + 1], r2 + a[lo + i + 2], r3 + a[lo + i + 3]
        r4, r5, r6, r7 = r4 + a[lo + i + 4], r5 + a[lo + i + 5], r6 + a[lo + i + 6], r7 + a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def _row_sum(a, n):  # pragma: no cover - compiled
    """``np.sum`` of a row of ``n`` entries (numpy's pairwise order, ``pairwise_sum``)."""
    return 0.0 + pairwise_sum(a, 0, n)


@njit(cache=True)
def _budget_excess(total, budget):  # pragma: no cover - compiled
    """``np.maximum(total - budget, 0) / budget`` (nan stays nan)."""
    excess = total - budget
    return (excess if (excess > 0.0 or np.isnan(excess)) else 0.0) / budget


def task_costs(scenario: Scenario, decision: Decision, link: Links, x=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per task (..., n): delay ``sum_k x_k D_k``, energy ``sum_k x_k E_k`` and cost
    ``delay + eps energy`` (docs/model.md sections 4-5), the terms of ``evaluate``'s objective."""
    if decision.partial:
        x = decision.fractions if x is None else x
        per_site = site_costs(scenario, decision, link)
        delay, energy = _weighted_sum(x, per_site.delay), _weighted_sum(x, per_site.energy)
    else:  # one-hot x: sum_k x_k v_k is the chosen row's value (the zeros add exactly)
        return _chosen_costs(scenario, decision, link)
    return delay, energy, delay + scenario.params.eps * energy


def objective(scenario: Scenario, decision: Decision, link: Links) -> np.ndarray:
    """``S(q) = sum_i cost_i``, ``evaluate``'s objective (the same floats) without its constraint check."""
    return np.sum(task_costs(scenario, decision, link)[2], axis=-1)


def _chosen_costs(scenario: Scenario, decision: Decision, link: Links) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Delay, energy and cost ``delay + eps energy`` (..., n) of the chosen row (MD, UAV, DC)
    of each task with integer sites: the cost table's rows (``costs.md_cost``,
    ``costs.uav_cost``, ``costs.dc_cost`` with ``rate``) evaluated only where chosen.

    Two compiled passes over the tasks of every (gain vector, decision) pair of the leading
    axes (a population at T gain vectors, ``with_gains``, is one call): the first gathers the
    arguments ``p g / (C B N0)`` of the rates' ``log1p`` at the offloaded entries, numpy's
    ``log1p`` takes them (so the rates are numpy's floats on every machine), the second
    finishes the rows, the same operations in the same order as the table's numpy
    expressions (no fused multiply-add), so every entry is the same float as the full
    table's (``tests/test_model.py``: against ``site_costs``, with nan and inf entries). A
    chosen nan becomes inf, and a site outside {MD, UAV, DC} costs 0, as in ``_weighted_sum``.
    """
    p = scenario.params
    own = (decision.site, decision.channels, decision.p_md, decision.p_uav, decision.f_uav, decision.f_md, decision.uav)
    dec_lead = own[0].shape[:-1]
    if any(v.shape[:-1] != dec_lead for v in own[1:]):
        dec_lead = np.broadcast_shapes(*(v.shape[:-1] for v in own))
    gains = link.uav_gain()
    g_lead = gains.shape[:-2]
    lead = np.broadcast_shapes(g_lead, dec_lead) if g_lead else dec_lead
    site, C, p_md, p_uav, f_uav, f_md, uav = (lead_rows(v, dec_lead) for v in own)
    gain, gi, di = link.gain_blocks, read_only(_row_index(g_lead, lead)), read_only(_row_index(dec_lead, lead))
    j, s, o, c = (read_only(v) for v in (scenario.task_md, scenario.s, scenario.o, scenario.c))
    B, N0, constants = _cost_constants(p)
    x_up, x_down = _rate_arguments(site, C, p_md, p_uav, uav, gain, gi, di, j, B, N0)
    with np.errstate(divide="ignore", invalid="ignore"):
        log_up, log_down = read_only(np.log1p(x_up)), read_only(np.log1p(x_down))
    out = _chosen_rows(site, C, p_md, p_uav, f_uav, f_md, gi, di, j, s, o, c, log_up, log_down, constants)
    return tuple(v.reshape(lead + (len(j),)) for v in out)


@per_params
def _cost_constants(p: Params) -> tuple[float, float, np.ndarray]:
    """``B``, ``N0`` and the constants of ``_chosen_rows`` (``B, kappa_md, kappa_uav, R_b,
    f_dc, P_b, eps, ln 2``) of one parameter set."""
    constants = np.array([p.B, p.kappa_md, p.kappa_uav, p.R_b, p.f_dc, p.P_b, p.eps, np.log(2.0)], dtype=float)
    constants.setflags(write=False)
    return float(p.B), float(p.N0), constants


def _row_index(shape: tuple, lead: tuple) -> np.ndarray:
    """(prod(lead),): the row of an array with leading axes ``shape`` that each index of the
    leading axes ``lead`` (which ``shape`` broadcasts to) reads."""
    if shape == lead:
        return np.arange(math.prod(lead))
    if not shape:
        return np.zeros(math.prod(lead), dtype=np.int64)
    return np.ascontiguousarray(np.broadcast_to(np.arange(math.prod(shape)).reshape(shape), lead).reshape(-1))


def lead_rows(v: np.ndarray, lead: tuple) -> np.ndarray:
    """``v`` (..., m) broadcast to the leading axes ``lead``, as rows (``as_rows``)."""
    return as_rows(v if v.shape[:-1] == lead else np.broadcast_to(v, lead + v.shape[-1:]))


def as_rows(v: np.ndarray) -> np.ndarray:
    """``v`` (..., m) as a read-only C-contiguous (rows, m) array (a view when it is one
    already; ``read_only``; ``v`` itself when it is a read-only one)."""
    if v.ndim == 2 and v.flags.c_contiguous:
        return read_only(v)
    return read_only(np.ascontiguousarray(v.reshape(math.prod(v.shape[:-1]), v.shape[-1])))


def as_blocks(v: np.ndarray) -> np.ndarray:
    """``v`` (..., U, K) as a read-only C-contiguous (rows, U, K) array (``as_rows`` of blocks)."""
    return read_only(np.ascontiguousarray(v.reshape((math.prod(v.shape[:-2]),) + v.shape[-2:])))


def read_only(v: np.ndarray) -> np.ndarray:
    """A read-only view of ``v``. The compiled kernels take their inputs read-only, so each is
    compiled once whether its arrays come writable or read-only (a ``DecodeMemo``'s); a
    read-only ``v`` is returned as it is."""
    if not v.flags.writeable:
        return v
    view = v.view()
    view.flags.writeable = False
    return view


@njit(cache=True, error_model="numpy")
def _rate_arguments(site, C, p_md, p_uav, uav, gain, gi, di, task_md, B, N0):  # pragma: no cover - compiled
    """``p g / (C B N0)`` of the uplink (``p_md``) and downlink (``p_uav``) rates at the
    offloaded entries, in the order ``_chosen_rows`` reads them; ``C <= 0`` counts as 1
    (``rate``: its rate is set to 0 afterwards); ``g`` the gain (rows, U, K) of the task's
    MD seen from its UAV (``task_gain``: an index outside ``[0, U)`` reads the nearest)."""
    top = gain.shape[1] - 1
    R, n = len(gi), len(task_md)
    count = 0
    for r in range(R):
        for i in range(n):
            if site[di[r], i] == 1 or site[di[r], i] == 2:
                count += 1
    up, down = np.empty(count), np.empty(count)
    k = 0
    for r in range(R):
        d, g = di[r], gi[r]
        for i in range(n):
            if site[d, i] == 1 or site[d, i] == 2:
                Ci = C[d, i] if C[d, i] > 0 else 1.0
                u = min(max(uav[d, i], 0), top)
                gj = gain[g, u, task_md[i]]
                up[k] = p_md[d, task_md[i]] * gj / (Ci * B * N0)
                down[k] = p_uav[d, i] * gj / (Ci * B * N0)
                k += 1
    return up, down


@njit(cache=True, error_model="numpy")
def _chosen_rows(site, C, p_md, p_uav, f_uav, f_md, gi, di, task_md, s, o, c, log_up, log_down,
                 k):  # pragma: no cover - compiled
    """The rows of ``_chosen_costs`` (R, n) -> delay, energy, cost; ``k`` the constants
    ``B, kappa_md, kappa_uav, R_b, f_dc, P_b, eps, ln 2``."""
    B, kappa_md, kappa_uav, R_b, f_dc, P_b, eps, ln2 = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7]
    R, n = len(gi), len(task_md)
    delay, energy, cost = np.empty((R, n)), np.empty((R, n)), np.empty((R, n))
    m = 0
    for r in range(R):
        d = di[r]
        for i in range(n):
            where = site[d, i]
            if where == 0:  # costs.md_cost
                f = f_md[d, task_md[i]]
                de, en = c[i] / f, kappa_md * c[i] * (f * f)
            elif where == 1 or where == 2:  # rate, costs.radio, costs.uav_cost | costs.dc_cost
                Ci = C[d, i]
                bw = (Ci if Ci > 0 else 1.0) * B
                r_up = bw * (log_up[m] / ln2) if Ci > 0 else 0.0
                r_down = bw * (log_down[m] / ln2) if Ci > 0 else 0.0
                m += 1
                up, down = s[i] / r_up, o[i] / r_down
                radio = p_md[d, task_md[i]] * up + p_uav[d, i] * down
                if where == 1:
                    fu = f_uav[d, i]
                    de, en = up + c[i] / fu + down, radio + kappa_uav * c[i] * (fu * fu)
                else:
                    de, en = up + (s[i] + o[i]) / R_b + c[i] / f_dc + down, radio + P_b * s[i] / R_b
            else:
                de, en = 0.0, 0.0
            de = np.inf if np.isnan(de) else de
            en = np.inf if np.isnan(en) else en
            delay[r, i], energy[r, i], cost[r, i] = de, en, de + eps * en
    return delay, energy, cost


def _weighted_sum(x: np.ndarray, per_site: np.ndarray) -> np.ndarray:
    """``sum_k x_k v_k`` over the sites with ``x_k > 0``; a chosen nan becomes inf."""
    with np.errstate(invalid="ignore"):
        weighted = x * per_site
    np.copyto(weighted, 0.0, where=x == 0)
    total = weighted.sum(axis=-1)
    total[np.isnan(total)] = np.inf
    return total


def constraint_amounts(scenario: Scenario, decision: Decision, link: Links, x=None, *, use=None, masks=None) -> dict:
    """Relative violation amount of every constraint (0 where satisfied), keyed by name.

    Each amount is the distance outside the feasible interval divided by the interval's
    scale (the upper bound), so amounts of different units are comparable. The budgets are
    (..., U), one per UAV (from ``use``, ``budget_use``'s, computed when not given); ``uav``
    (..., n) is 1 where an offloaded task's UAV is not one of the fleet's. ``masks``: the
    decision's ``site_masks`` when the caller has them.
    """
    p = scenario.params
    masks = site_masks(decision, x) if masks is None else masks
    fields_ = (decision.p_md, decision.f_md, decision.channels, decision.p_uav, decision.f_uav, decision.uav)
    lead = masks[0].shape[:-1]
    if any(v.shape[:-1] != lead for v in masks[1:] + fields_):
        lead = np.broadcast_shapes(*(v.shape[:-1] for v in masks + fields_))
    out = _amount_rows(*(lead_rows(v, lead) for v in masks + fields_), read_only(scenario.task_md),
                       link.can_rows, _amount_bounds(p))
    p_md, f_md, channels, p_uav, f_uav, link_, uav = (v.reshape(lead + v.shape[-1:]) for v in out)
    channels_used, cpu_used = budget_use(scenario, decision, x) if use is None else use
    return {
        "site": _site_amount(decision),
        "p_md": p_md, "f_md": f_md, "channels": channels, "p_uav": p_uav, "f_uav": f_uav,
        "channel_budget": _budget_amount(channels_used, p.N_c),
        "uav_cpu_budget": _budget_amount(cpu_used, p.F_U),
        "link": link_,
        "uav": uav,
    }


def budget_use(scenario: Scenario, decision: Decision, x=None) -> tuple[np.ndarray, np.ndarray]:
    """Each UAV's budget use (..., U): the channels of the offloaded tasks it serves and the
    frequencies (Hz) of the tasks it computes (``site_masks``), sums in numpy's order."""
    return uav_budget_use(decision, scenario.n_uav, x)


def uav_budget_use(decision: Decision, n_uav: int, x=None, *, masks=None) -> tuple[np.ndarray, np.ndarray]:
    """``budget_use`` of a decision served by ``n_uav`` UAVs (``masks``: its ``site_masks``
    when the caller has them)."""
    offloaded, on_uav, _ = site_masks(decision, x) if masks is None else masks
    return (per_uav_sum(decision.channels, offloaded, decision.uav, n_uav),
            per_uav_sum(decision.f_uav, on_uav, decision.uav, n_uav))


def per_uav_sum(values, used, uav, n_uav: int) -> np.ndarray:
    """(..., U): ``np.sum`` over the entries of ``values`` (..., n) that are ``used`` and served
    by UAV u, each UAV's row masked to 0 elsewhere (one UAV: ``np.sum(np.where(used, values,
    0), axis=-1)``, its floats)."""
    used, uav = np.asarray(used, dtype=bool), np.asarray(uav)
    if n_uav == 1:  # one UAV's row, without the UAV axis's comparison table
        served = (used & (uav == 0))[..., None, :]
    else:
        served = used[..., None, :] & (uav[..., None, :] == np.arange(n_uav)[:, None])
    return np.sum(np.where(served, np.asarray(values, dtype=float)[..., None, :], 0.0), axis=-1)


@njit(cache=True)
def _amount_rows(offloaded, on_uav, local, p_md, f_md, channels, p_uav, f_uav, uav, task_md, can_offload,
                 b):  # pragma: no cover - compiled
    """The interval amounts of ``constraint_amounts`` on rows (R, n | K): ``p_md`` of the MDs
    that upload a task, ``f_md`` of those that compute one, channels and ``p_uav`` of the
    offloaded tasks, ``f_uav`` of the UAV tasks (``_interval_amount_of``; ``b`` their bounds,
    lo and hi in that order), ``link``: 1 where a task is offloaded but its MD may not reach
    its UAV (``can_offload`` (U, K)), and ``uav``: 1 where an offloaded task's UAV is not in
    ``[0, U)``."""
    R, n = offloaded.shape
    K = p_md.shape[1]
    U = can_offload.shape[0]
    uploads, computes = np.zeros((R, K), dtype=np.bool_), np.zeros((R, K), dtype=np.bool_)
    a_C, a_pu, a_fu, a_link = np.zeros((R, n)), np.zeros((R, n)), np.zeros((R, n)), np.zeros((R, n))
    a_uav = np.zeros((R, n))
    a_pm, a_fm = np.zeros((R, K)), np.zeros((R, K))
    for r in range(R):
        for i in range(n):
            if offloaded[r, i]:
                uploads[r, task_md[i]] = True
                a_C[r, i] = _interval_amount_of(channels[r, i], b[4], b[5])
                a_pu[r, i] = _interval_amount_of(p_uav[r, i], b[6], b[7])
                u = uav[r, i]
                if u < 0 or u >= U:
                    a_uav[r, i] = 1.0
                elif not can_offload[u, task_md[i]]:
                    a_link[r, i] = 1.0
            if on_uav[r, i]:
                a_fu[r, i] = _interval_amount_of(f_uav[r, i], b[8], b[9])
            if local[r, i]:
                computes[r, task_md[i]] = True
        for k in range(K):
            if uploads[r, k]:
                a_pm[r, k] = _interval_amount_of(p_md[r, k], b[0], b[1])
            if computes[r, k]:
                a_fm[r, k] = _interval_amount_of(f_md[r, k], b[2], b[3])
    return a_pm, a_fm, a_C, a_pu, a_fu, a_link, a_uav


@njit(cache=True)
def _interval_amount_of(v, lo, hi):  # pragma: no cover - compiled
    """The amount of one used entry: ``(max(lo - v, 0) + max(v - hi, 0)) * (1 / hi)``, 1 for nan."""
    if np.isnan(v):
        return 1.0
    below, above = lo - v, v - hi
    return ((below if below > 0.0 else 0.0) + (above if above > 0.0 else 0.0)) * (1.0 / hi)


def site_masks(decision: Decision, x=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(..., n) bool: offloaded (a positive UAV or DC share), on the UAV, local (a positive
    MD share); for integer sites read off the sites (an invalid site is none of them)."""
    if decision.partial or x is not None:
        x = decision.fractions if x is None else x
        return (x[..., UAV] + x[..., DC]) > 0, x[..., UAV] > 0, x[..., MD] > 0
    site = decision.site
    return (site == UAV) | (site == DC), site == UAV, site == MD


def any_task_of_md(mask: np.ndarray, task_md: np.ndarray, K: int) -> np.ndarray:
    """(..., K): whether any task of MD j satisfies ``mask`` (..., n): an OR over each MD's
    tasks, one compiled pass over the tasks of every decision; memory O(K) per decision."""
    mask = np.asarray(mask, dtype=bool)
    return _any_per_md(as_rows(mask), read_only(np.asarray(task_md, dtype=np.int64)), int(K)).reshape(mask.shape[:-1] + (K,))


@njit(cache=True)
def _any_per_md(mask, task_md, K):  # pragma: no cover - compiled
    """``any_task_of_md`` on rows (R, n) -> (R, K)."""
    out = np.zeros((mask.shape[0], K), dtype=np.bool_)
    for r in range(mask.shape[0]):
        for i in range(mask.shape[1]):
            if mask[r, i]:
                out[r, task_md[i]] = True
    return out


def _budget_amount(total, budget) -> np.ndarray:
    """``max(total - budget, 0) / budget`` of each UAV's use ``total`` (..., U)."""
    return np.maximum(total - budget, 0.0) / budget


def _site_amount(decision: Decision) -> np.ndarray:
    """0 for valid site vectors: integers in {0, 1, 2}, or fractions in [0, 1] summing to 1."""
    if decision.partial:
        x = np.asarray(decision.site, dtype=float)
        outside = np.sum(np.maximum(-x, 0.0) + np.maximum(x - 1.0, 0.0), axis=-1)
        return outside + np.abs(np.sum(x, axis=-1) - 1.0)
    s = np.asarray(decision.site)
    return np.where((s >= 0) & (s <= 2), 0.0, 1.0)


# ---------------------------------------------------------------------------------------
# Trajectory value (docs/model.md section 6, paper eq. 3)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrajectoryValue:
    """``R = length + turn_cost`` of a polyline; lengths in cells (docs/model.md section 6)."""

    R: float
    length: float
    turns: int
    turn_cost: float


def turn_angles_deg(points) -> np.ndarray:
    """Angle in degrees between successive headings of a polyline (zero-length legs dropped)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    legs = np.diff(p, axis=0)
    legs = legs[np.hypot(legs[:, 0], legs[:, 1]) > 0]
    if len(legs) < 2:
        return np.zeros(0)
    h = np.arctan2(legs[:, 1], legs[:, 0])
    dh = np.abs(np.angle(np.exp(1j * np.diff(h))))
    return np.degrees(dh)


def polyline_length(points, *, unit: float = 1.0) -> float:
    """The ``length`` of ``trajectory_value``: the sum of the legs, in cells (``points`` in
    length units, ``unit`` the cell side), without the turns."""
    p = np.asarray(points, dtype=float).reshape(-1, 2) / unit
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0


def trajectory_value(points, *, phi: float = 2.0, unit: float = 1.0) -> TrajectoryValue:
    """Paper eq. (3): ``R = sum_t d_u(t) + sum_z (theta_z / 180)^phi``.

    ``points`` is the polyline (grid cell centres or a grid-free path) in length units,
    ``unit`` the cell side in those units, so step lengths are counted in cells. A turn
    is a vertex where the heading changes (theta > 1e-9 degrees); collinear vertices cost
    nothing.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2) / unit
    length = polyline_length(p)
    theta = turn_angles_deg(p)
    theta = theta[theta > 1e-9]
    turn_cost = float(np.sum((theta / 180.0) ** phi))
    return TrajectoryValue(R=length + turn_cost, length=length, turns=int(len(theta)), turn_cost=turn_cost)
