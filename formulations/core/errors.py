"""The project's exception types; the CLI maps them to exit codes (docs/interface.md)."""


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
