"""The project's exception types; the CLI maps them to exit codes (docs/interface.md)."""

from contextlib import contextmanager


class UavfogError(Exception):
    """Base class of every error uavfog raises on purpose."""

    exit_code = 1


class InputError(UavfogError, ValueError):
    """Malformed or inconsistent input: a file, field or argument (exit code 2)."""

    exit_code = 2


class MethodError(InputError):
    """A method (a plug-in, or one of ours) failed the gate: it raised, exited, or returned
    a result the model rejects (``formulations.gate``). Exit code 2, naming the method."""

    exit_code = 2


class InfeasibleError(UavfogError):
    """The input is well formed but has no solution: no path, no feasible decision (exit code 3)."""

    exit_code = 3


class SolverError(UavfogError):
    """A solver failed or returned something the model rejects (exit code 1)."""

    exit_code = 1


def one_line(exc) -> str:
    """``exc`` (an exception or a message) as one line: its words joined by single spaces,
    or its type's name when it says nothing (the CLI's one-line messages)."""
    return " ".join(str(exc).split()) or type(exc).__name__


@contextmanager
def named(label: str | None):
    """An ``InputError`` raised inside reported as an error of the input ``label``
    (``label: message``; None: as it is). The command line names its options this way."""
    try:
        yield
    except InputError as exc:
        if label is None:
            raise
        raise InputError(f"{label}: {exc}") from None


class Labels:
    """How errors name each input: ``Labels({"at": "--at"})["at"]`` is ``"--at"``; an input
    not given is named by its own key (the Python parameter's name). The command line
    passes its flags."""

    def __init__(self, names: dict[str, str] | None = None):
        self._names = dict(names or {})

    def __getitem__(self, key: str) -> str:
        return self._names.get(key, key)


#: The Python parameters' names.
PARAMETERS = Labels()
