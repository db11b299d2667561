"""``njit`` that imports numba on a kernel's first use, not when its module is imported.

Importing numba takes a large part of a second; a command that never calls a compiled
kernel (``uavfog --help``, a scenario written to a file) should not pay it. ``njit(**options)``
returns a ``Kernel``: a stand-in holding the Python function and numba's options. The first
call (or any attribute numba's dispatcher has: ``signatures``, ``_cache``, ...) imports
numba and builds the dispatcher, ``numba.njit(**options)(function)``, exactly as the
decorator would have at import. Before that, every other ``Kernel`` the function names among
its globals is built too and put in its place in the function's module, so numba, which
resolves a called kernel through the caller's globals when it compiles, finds dispatchers
there; the built kernel replaces its own stand-in in its module the same way. A kernel
decorated with numba's own ``njit`` may call a ``Kernel`` too: numba types it through the
dispatcher's ``_numba_type_``. Compiled code and numba's on-disk cache (``cache=True``) are
those of the plain decorator.
"""

from __future__ import annotations

import threading
import types

_BUILD_LOCK = threading.RLock()


class Kernel:
    """A numba kernel built on first use (module doc); called like the dispatcher."""

    def __init__(self, function: types.FunctionType, options: dict):
        self.py_func = function
        self.options = options
        self._dispatcher = None
        self.__name__, self.__qualname__ = function.__name__, function.__qualname__
        self.__doc__, self.__module__ = function.__doc__, function.__module__

    def dispatcher(self):
        """numba's dispatcher of the function, built (and its callees first) once."""
        if self._dispatcher is None:
            with _BUILD_LOCK:
                if self._dispatcher is None:
                    self._dispatcher = _build(self.py_func, self.options)
                    module_globals = self.py_func.__globals__
                    if module_globals.get(self.__name__) is self:
                        module_globals[self.__name__] = self._dispatcher
        return self._dispatcher

    def __call__(self, *args, **kwargs):
        return self.dispatcher()(*args, **kwargs)

    def __getattr__(self, name: str):
        if name.startswith("__") or name == "_dispatcher":
            raise AttributeError(name)
        return getattr(self.dispatcher(), name)


def _build(function: types.FunctionType, options: dict):
    """``numba.njit(**options)(function)``, after the kernels ``function`` calls (module doc)."""
    import numba

    module_globals = function.__globals__
    for name in _global_names(function.__code__):
        value = module_globals.get(name)
        if isinstance(value, Kernel):
            module_globals[name] = value.dispatcher()
    return numba.njit(**options)(function)


def _global_names(code: types.CodeType) -> set[str]:
    """The global names ``code`` and the code objects nested in it refer to."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _global_names(const)
    return names


def njit(function=None, **options):
    """``@njit`` or ``@njit(cache=True, ...)``: a ``Kernel`` (module doc)."""
    if function is None:
        return lambda f: Kernel(f, options)
    return Kernel(function, options)
