"""The one registry of methods: name -> spec -> entry point and settings (docs/architecture.md).

Every assignment method is a module with ``solve(scenario, *, at, settings, rng,
callback)``; every planner a module with ``plan(grid, start, goal, *, settings, rng)``
(docs/interface.md "Python API"). The CLI, the missions, the sweeps, the figures and the
tests read this table, so adding a method is one module plus one ``register`` call.

Outside packages register theirs without editing uavfog, either by calling
``register(MethodSpec(...))`` or through the entry-point group ``uavfog.methods``: each
entry point names a ``MethodSpec`` (or an iterable of them, or a callable returning
either), loaded the first time the registry is read::

    [project.entry-points."uavfog.methods"]
    greedy = "my_package.greedy:SPEC"

Capabilities a spec may declare (``CAPABILITIES``): ``lower_bound`` (the result carries a
proven lower bound on S*(q)), ``stochastic`` (the answer depends on ``rng``), ``exact``
(status ``optimal`` means proven optimal; the gate keeps it only with ``lower_bound`` and a
certified gap within ``formulations.core.result.OPTIMALITY_TOLERANCE``), ``paper`` (one of the paper's algorithms),
``replay`` (an assignment method whose module has ``replayer(scenario, *, settings, seed,
callback=None)``: the stop search replays its seeded runs along a range piece instead of
solving every slot; the contract is ``heuristics.assignment.replay``'s, docs/tdo.md
"Declaring replay"), ``bound_only`` (the method returns a bound, no decision or path: a
mission cannot use it, ``formulations.mission.run``), ``fleet`` (an assignment method that
serves a fleet, ``n_uav > 1``, docs/model.md section 12: it reads each UAV's links, gives
every task a ``uav`` and keeps each UAV's budgets; a method without it is refused on a
fleet before it runs, ``formulations.gate.refuse_unless_fleet``). A method's settings derive
from ``formulations.core.settings.Settings`` (every field with its range, checked where the
settings are made); what stops it is their ``termination``
(``formulations.core.termination``): a method takes a time limit when that reads
``time_limit`` (seconds, the whole call), and an iteration budget is always
``termination.max_iterations``. Before a method runs, ``check_allocation`` refuses
settings that would allocate more than the cap on this problem.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field, fields, is_dataclass
from functools import partial

from formulations.core.errors import InputError, MethodError, UavfogError
from formulations.core.plugins import load_entry_points
from formulations.core.settings import check_allocation, problem_sizes
from formulations.core.termination import check_time_limit, takes_time_limit, with_time_limit

KINDS = ("assignment", "planner")
ENTRY = {"assignment": "solve", "planner": "plan"}
CAPABILITIES = frozenset({"lower_bound", "stochastic", "exact", "paper", "replay", "bound_only", "fleet"})
ENTRY_POINT_GROUP = "uavfog.methods"


@dataclass(frozen=True, kw_only=True)
class MethodSpec:
    """One method: its name, kind, the module holding its entry point and its settings class.

    ``module`` is a dotted module path; ``settings`` the name of its keyword-only settings
    dataclass in that module (None: the method takes none). Modules are imported only
    when the method is used, so a registry listing costs nothing.
    """

    name: str
    kind: str
    module: str
    settings: str | None = None
    capabilities: frozenset = field(default_factory=frozenset)
    summary: str = ""

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InputError(f"method {self.name!r}: kind must be one of {KINDS}, got {self.kind!r}")
        unknown = set(self.capabilities) - CAPABILITIES
        if unknown:
            raise InputError(f"method {self.name!r}: unknown capabilities {sorted(unknown)} (known: {sorted(CAPABILITIES)})")
        object.__setattr__(self, "capabilities", frozenset(self.capabilities))

    def load(self):
        """The module of the entry point (InputError if it is not installed, MethodError
        if importing it fails)."""
        try:
            return importlib.import_module(self.module)
        except ModuleNotFoundError as exc:
            if exc.name and self.module.startswith(exc.name):
                raise InputError(f"method {self.name!r}: module {self.module} is not installed") from None
            raise MethodError(f"method {self.name!r}: importing {self.module} failed: {exc}") from None
        except UavfogError:
            raise
        except Exception as exc:  # noqa: BLE001 -- a broken module is its method's error
            raise MethodError(f"method {self.name!r}: importing {self.module} failed: {type(exc).__name__}: {exc}") from None

    @property
    def entry(self):
        """The entry point as every caller must call it: ``module.solve`` (assignment) or
        ``module.plan`` (planner) behind the gate (``formulations.gate``): what the method
        raises or returns is checked and re-certified by the model, and a failure is this
        method's ``MethodError``. Picklable (a parallel sweep or search ships it)."""
        return partial(_ENTRIES[self.kind], self)

    def raw_entry(self):
        """The module's own function, unchecked: for the gate only."""
        function = getattr(self.load(), ENTRY[self.kind], None)
        if not callable(function):
            raise MethodError(f"method {self.name!r}: module {self.module} has no function {ENTRY[self.kind]}()")
        return function

    def settings_class(self):
        """The settings dataclass, or None."""
        return None if self.settings is None else getattr(self.load(), self.settings)

    def make_settings(self, values: dict | None = None, *, time_limit: float | None = None):
        """Settings from plain values (nested dataclasses as dicts), defaults elsewhere.

        ``time_limit`` (seconds) becomes ``termination.time_limit``
        (``termination.with_time_limit``); InputError when the method takes none. Returns
        None for a method without settings and no values.
        """
        time_limit = self.time_limit(time_limit)
        cls = self.settings_class()
        if cls is None:
            if values:
                raise InputError(f"method {self.name!r} takes no settings, got {sorted(values)}")
            return None
        settings = build_settings(cls, values or {})
        return settings if time_limit is None else with_time_limit(settings, time_limit, method=self.name)

    def check_allocation(self, settings, sizes: dict[str, int]) -> None:
        """What ``settings`` (None: the defaults) would allocate on a problem of ``sizes``,
        refused above the cap (``formulations.core.settings.check_allocation``)."""
        cls = self.settings_class()
        if settings is None and cls is not None:
            settings = cls()
        check_allocation(settings, sizes, f"method {self.name!r}")

    def time_limit(self, value, name: str = "time_limit") -> float | None:
        """``value`` checked as this method's time limit (``termination.check_time_limit``,
        errors naming ``name``); InputError when the method takes none."""
        value = check_time_limit(value, name)
        if value is not None and not takes_time_limit(self.settings_class()):
            raise InputError(f"{name}: method {self.name!r} takes no time limit")
        return value


def _solve(spec: MethodSpec, scenario, **kwargs):
    """An assignment method's ``solve(scenario, at=, settings=, rng=, callback=)``, vetted; a
    fleet only for a method that declares ``fleet``."""
    from formulations import gate

    gate.refuse_unless_fleet(spec, scenario)
    spec.check_allocation(kwargs.get("settings"), problem_sizes(scenario=scenario))
    result = gate.call(spec, spec.raw_entry(), scenario, **kwargs)
    return gate.vet(spec, scenario, kwargs.get("at"), result)


def _plan(spec: MethodSpec, grid, start, goal, **kwargs):
    """A planner's ``plan(grid, start, goal, settings=, rng=)``, vetted (R with the
    settings' turn exponent ``phi``, the default 2 without settings)."""
    from formulations import gate

    spec.check_allocation(kwargs.get("settings"), problem_sizes(grid=grid))
    result = gate.call(spec, spec.raw_entry(), grid, start, goal, **kwargs)
    phi = getattr(kwargs.get("settings"), "phi", 2.0)
    return gate.vet_path(spec, grid, tuple(int(v) for v in start), tuple(int(v) for v in goal), result, phi=phi)


_ENTRIES = {"assignment": _solve, "planner": _plan}


class Method:
    """A method as the missions and benchmarks use it (``load``): its ``solve``/``plan``
    is ``spec.entry`` (behind the gate), any other attribute its module's (``replayer``,
    the settings classes)."""

    def __init__(self, spec: MethodSpec):
        self.spec = spec

    def __getattr__(self, name):
        if name == "spec" or name.startswith("__"):
            raise AttributeError(name)
        if name == ENTRY[self.spec.kind]:
            return self.spec.entry
        return getattr(self.spec.load(), name)


def build_settings(cls, values: dict):
    """``cls(**values)`` where nested dataclass fields may be given as dicts (recursively);
    lists become tuples. InputError naming unknown keys."""
    import typing

    hints = typing.get_type_hints(cls)
    names = {f.name for f in fields(cls)}
    unknown = set(values) - names
    if unknown:
        raise InputError(f"{cls.__name__}: unknown settings {sorted(unknown)} (known: {sorted(names)})")
    kwargs = {}
    for f in fields(cls):
        if f.name not in values:
            continue
        value, typ = values[f.name], hints[f.name]
        sub = [t for t in typing.get_args(typ) or (typ,) if is_dataclass(t)]
        if isinstance(value, dict) and sub:
            value = build_settings(sub[0], value)
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[f.name] = value
    return cls(**kwargs)


_TABLE: dict[tuple[str, str], MethodSpec] = {}
_ENTRY_POINTS_LOADED = False


def register(spec: MethodSpec, *, replace_existing: bool = False) -> MethodSpec:
    """Add ``spec``; InputError if its (kind, name) is taken and ``replace_existing`` is False."""
    key = (spec.kind, spec.name)
    if key in _TABLE and not replace_existing and _TABLE[key] != spec:
        raise InputError(f"a {spec.kind} method named {spec.name!r} is already registered ({_TABLE[key].module})")
    _TABLE[key] = spec
    return spec


def unregister(kind: str, name: str) -> None:
    """Remove a method (tests that register toy methods clean up with this)."""
    _TABLE.pop((kind, name), None)


def get(kind: str, name: str) -> MethodSpec:
    """The spec of ``name``; InputError naming the choices if unknown (the CLI adds its option)."""
    load_plugins()
    spec = _TABLE.get((kind, name))
    if spec is None:
        broken = [f"plug-in {d!r}: {why}" for (d, ep), why in BROKEN.items() if ep == name]
        if broken:
            raise InputError(f"{kind} method {name!r} is not available: its entry point is broken ({'; '.join(broken)})")
        raise InputError(f"unknown {kind} method {name!r} (expected one of {', '.join(names(kind))})")
    return spec


def names(kind: str, *, capability: str | None = None, without: str | None = None) -> tuple[str, ...]:
    """Registered names of ``kind`` in registration order (built-ins first), those declaring
    ``capability`` (if given) and not ``without`` (if given)."""
    return tuple(s.name for s in specs(kind) if (capability is None or capability in s.capabilities)
                 and (without is None or without not in s.capabilities))


def specs(kind: str) -> tuple[MethodSpec, ...]:
    if kind not in KINDS:
        raise InputError(f"kind must be one of {KINDS}, got {kind!r}")
    load_plugins()
    return tuple(s for (k, _), s in _TABLE.items() if k == kind)


def load(kind: str, name: str) -> Method:
    """Method ``name`` with its entry point behind the gate (``Method``; InputError if
    unknown or not installed)."""
    spec = get(kind, name)
    spec.load()
    return Method(spec)


#: Entry points that could not be loaded: ``(distribution, entry point name) -> reason``.
BROKEN: dict[tuple[str, str], str] = {}


def load_plugins() -> None:
    """Register what installed packages declare in ``uavfog.methods`` (once).

    A broken entry point (its import fails, it names something that is not a
    ``MethodSpec``, a factory raises or returns something else) is one ``PluginWarning``
    naming the distribution and the entry point (``formulations.core.plugins``), is
    skipped, and is kept in ``BROKEN``: only a command that asks for a method of that name
    fails (``get``), with the reason.
    """
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True

    def take(ep) -> None:
        for spec in _entry_point_specs(ep):
            register(spec, replace_existing=True)

    BROKEN.update(load_entry_points(ENTRY_POINT_GROUP, take))


def _entry_point_specs(ep) -> tuple[MethodSpec, ...]:
    """The specs entry point ``ep`` names: a MethodSpec, an iterable of them, or a
    callable returning either; TypeError for anything else."""
    obj = ep.load()
    if callable(obj) and not isinstance(obj, MethodSpec):
        obj = obj()
    if isinstance(obj, MethodSpec):
        return (obj,)
    try:
        specs_ = tuple(obj)
    except TypeError:
        raise TypeError(f"{ep.value} is a {type(obj).__name__}, not a MethodSpec or an iterable of them") from None
    bad = [s for s in specs_ if not isinstance(s, MethodSpec)]
    if bad or not specs_:
        raise TypeError(f"{ep.value} gives {type(bad[0]).__name__ if bad else 'nothing'}, not a MethodSpec")
    return specs_


def _builtin(name, kind, module, settings, *caps, summary=""):
    register(MethodSpec(name=name, kind=kind, module=module, settings=settings, capabilities=frozenset(caps), summary=summary))


_builtin("relax", "assignment", "formulations.assignment.relax", "RelaxSettings", "lower_bound", "bound_only", "fleet",
         summary="convex relaxation: a certified lower bound and its rounding")
_builtin("exact", "assignment", "formulations.assignment.exact", "ExactSettings", "lower_bound", "exact", "fleet",
         summary="MILP over channel levels (HiGHS), polished by the NLP")
_builtin("nlp", "assignment", "formulations.assignment.nlp", "NlpSettings", "stochastic", "fleet",
         summary="CasADi/IPOPT over powers, frequencies and channels at fixed sites")
_builtin("best", "assignment", "formulations.assignment.best", "BestSettings", "lower_bound", "exact", "fleet",
         summary="relaxation, rounding, exact and polish: the best certified answer")
_builtin("exact", "planner", "formulations.paths.exact", "ExactPathSettings", "exact",
         summary="exact minimum of R over 8-connected grid paths")
_builtin("euclid", "planner", "formulations.paths.euclid", "EuclidSettings", "lower_bound", "exact", "bound_only",
         summary="Euclidean shortest path among the obstacle cells: a lower bound on any path's length")
