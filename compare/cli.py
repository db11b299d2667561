"""The ``uavfog`` command line (docs/interface.md).

Each subcommand lives in its own module under ``compare/commands/`` with a
``register(subparsers)`` function that adds its parser and sets ``func(args) -> dict``
(and optionally ``summarize(dict) -> lines``); ``main`` prints the returned object as JSON
(``--json``) or as text (``compare.commands.output``), and maps the project's exceptions to
the exit codes of docs/interface.md: 2 bad input, 3 infeasible or no path, 1 internal
error, each with a one-line message on stderr. ``main`` alone configures logging (``-v``,
``-vv``, ``-q``, on the ``uavfog`` logger) and the progress display (``--progress``).
The console script is ``uavfog.cli:main``, which checks the install first; it and ``python
-m compare`` end the process through ``exit_process``.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import difflib
import importlib
import json
import logging
import os
import re
import sys
import threading
import time
import warnings

from compare import progress
from compare.commands.output import render
from formulations.core.errors import InputError, UavfogError, one_line
from formulations.core.log import ROOT as LOGGER
from formulations.core.result import json_value

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = (
    "compare.commands.scenario",
    "compare.commands.evaluate",
    "compare.commands.solve",
    "compare.commands.plan",
    "compare.commands.maps",
    "compare.commands.mission",
    "compare.commands.stream",
    "compare.commands.reproduce",
    "compare.commands.methods",
    "compare.commands.bench",
    "compare.commands.cache",
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as an InputError (exit 2, one line); an unknown
    subcommand gets the closest one (``uavfog slove``: did you mean solve?)."""

    def error(self, message):
        typo = re.search(r"invalid choice: '([^']*)'", message)
        if typo and self._subparsers is not None:
            names = list(self._subparsers._group_actions[0].choices)
            close = difflib.get_close_matches(typo.group(1), names, n=1)
            if close:
                message = f"unknown command {typo.group(1)!r} (did you mean {close[0]}?)"
        raise InputError(f"{self.prog}: {message}")


class _SubcommandParser(_Parser):
    """A subcommand's parser: an unknown option is named as such (with a close match) before
    any missing required option, so ``--metod ca`` is not reported as a missing ``--method``."""

    def parse_known_args(self, args=None, namespace=None):
        self._seen = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def error(self, message):
        unknown = unknown_options(self, getattr(self, "_seen", ()))
        if unknown:
            raise InputError(f"{self.prog}: {unknown_option_message(self, unknown[0])}")
        super().error(message)


def unknown_options(parser: argparse.ArgumentParser, args) -> list[str]:
    """The option-like words of ``args`` that ``parser`` does not know (abbreviations of a
    known long option and clusters of known short flags, ``-vv``, count as known)."""
    known = parser._option_string_actions
    out = []
    for word in args:
        if word == "--":
            break
        if not word.startswith("-") or word == "-" or parser._negative_number_matcher.match(word):
            continue
        name = word.split("=", 1)[0]
        if name in known or (name.startswith("--") and any(o.startswith(name) for o in known)) \
                or (not name.startswith("--") and name[:2] in known):
            continue
        out.append(name)
    return out


def unknown_option_message(parser: argparse.ArgumentParser, name: str) -> str:
    longs = [o for o in parser._option_string_actions if o.startswith("--")]
    close = difflib.get_close_matches(name, longs, n=1, cutoff=0.6)
    return f"unknown option {name}" + (f" (did you mean {close[0]}?)" if close else "")


def add_global_flags(parser: argparse.ArgumentParser, where: str) -> None:
    """``-v``/``-vv``, ``-q`` and ``--progress``, before or after the subcommand (``where``
    keeps the two counts apart: argparse would let the subcommand's reset the top's)."""
    parser.add_argument("-v", "--verbose", dest=f"verbose_{where}", action="count", default=0,
                        help="-v: say what is solved with what (INFO); -vv: DEBUG and the solvers' own logs")
    parser.add_argument("-q", "--quiet", dest=f"quiet_{where}", action="store_true", help="print errors only (no progress, no warnings)")
    parser.add_argument("--progress", dest=f"progress_{where}", action="store_true",
                        help="show progress on stderr even when it is not a terminal")


def build_parser(version: str | None = None) -> argparse.ArgumentParser:
    parser = _Parser(prog="uavfog", description="UAV-assisted fog computing: paper methods and certified bounds")
    if version is not None:
        parser.add_argument("--version", action="version", version=f"uavfog {version}")
    add_global_flags(parser, "top")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_SubcommandParser)
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    for command in sub.choices.values():
        add_global_flags(command, "sub")
    return parser


def print_result(obj: dict, as_json: bool, summarize=None) -> None:
    """Exactly one JSON object (``--json``), else the command's summary or ``render``."""
    if as_json:  # one ``dumps`` (json's C encoder; ``json.dump`` encodes in Python, piece by piece)
        sys.stdout.write(json.dumps(json_value(obj), allow_nan=False) + "\n")
    else:
        lines = summarize(obj) if summarize is not None else render(obj)
        sys.stdout.write("\n".join(lines) + "\n")


#: A process start further back than this is not this command's (a kernel clock read
#: differently): ``process_start`` then falls back to now.
MAX_START_UP_S = 60.0


def process_start() -> float:
    """When this process started, on the ``time.monotonic`` clock: the kernel's start time of
    the process (Linux ``/proc/self/stat``, in clock ticks since boot), else now. Where a
    command's ``--time-limit`` starts (docs/interface.md "Time limits"): the interpreter's
    start-up and the imports count against it."""
    now = time.monotonic()
    try:
        with open("/proc/self/stat", "rb") as f:
            ticks = int(f.read().rsplit(b")", 1)[1].split()[19])
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return now
    return now - age if 0.0 <= age <= MAX_START_UP_S else now


def main(argv: list[str] | None = None, *, version: str | None = None, started: float | None = None) -> int:
    """Run one command; exit code (module doc). ``started`` (``time.monotonic``): where its
    ``--time-limit`` starts; the console scripts pass ``process_start()``, an in-process
    call defaults to now."""
    started = time.monotonic() if started is None else started
    handler = None
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            parser = build_parser(version)
            args, extra = parser.parse_known_args(argv)
            if extra:
                raise InputError(_extra_message(parser, args, extra))
            verbose, quiet = args.verbose_top + args.verbose_sub, args.quiet_top or args.quiet_sub
            if quiet:
                warnings.showwarning = _no_warning
            handler = _configure_logging(log_level(verbose, quiet))
            progress.configure("off" if quiet else "on" if args.progress_top or args.progress_sub else "auto")
            args.started = started
            with _solver_logs_on_stderr(verbose >= 2):
                result = args.func(args)
            print_result(result, getattr(args, "json", False), getattr(args, "summarize", None))
            sys.stdout.flush()
        return 0
    except BrokenPipeError:  # the reader closed stdout early (``uavfog ... | head``): stop quietly
        _silence_stdout()
        return 0
    except RecursionError:
        print("uavfog: error: input nested too deeply", file=sys.stderr)
        return 2
    except UavfogError as exc:
        print(f"uavfog: error: {one_line(exc)}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("uavfog: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal error: still one line, exit 1
        print(f"uavfog: internal error: {type(exc).__name__}: {one_line(exc)}", file=sys.stderr)
        return 1
    finally:
        _remove_logging(handler)
        progress.configure("auto")


def exit_process(code: int):
    """End this process with ``code`` right after its output: flush stdout and stderr, run the
    ``atexit`` handlers (logging's, temporary files', ...), then skip the interpreter's
    teardown of the loaded modules (numba, scipy, cvxpy, casadi: up to a second on a busy
    machine, after the answer is out but inside the process's wall clock, which a
    ``--time-limit`` bounds). With another non-daemon thread alive, the ordinary exit
    (``SystemExit``), which waits for it."""
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        raise SystemExit(code)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(code)


def log_level(verbose: int, quiet: bool) -> int:
    """``-q``: ERROR; none: WARNING; ``-v``: INFO; ``-vv``: DEBUG."""
    if quiet:
        return logging.ERROR
    return (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]


def _extra_message(parser, args, extra: list[str]) -> str:
    """Words no parser took: an unknown option (named, with a close match) or a stray argument."""
    command = parser._subparsers._group_actions[0].choices[args.command]
    options = [w for w in extra if w.startswith("-") and w != "-"]
    if options:
        return f"{command.prog}: {unknown_option_message(command, options[0].split('=', 1)[0])}"
    return f"{command.prog}: unexpected argument {extra[0]!r}"


class _Formatter(logging.Formatter):
    """``uavfog: info: ...``; DEBUG lines name their logger."""

    def format(self, record: logging.LogRecord) -> str:
        where = f"{record.name.removeprefix(LOGGER + '.')}: " if record.levelno <= logging.DEBUG else ""
        text = f"uavfog: {record.levelname.lower()}: {where}{record.getMessage()}"
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        return text


def _configure_logging(level: int) -> logging.Handler:
    """One stderr handler on the ``uavfog`` logger, for this call of ``main``."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Formatter())
    logger = logging.getLogger(LOGGER)
    handler._saved = (logger.level, logger.propagate)
    logger.setLevel(level)
    logger.propagate = False
    logger.addHandler(handler)
    return handler


def _remove_logging(handler: logging.Handler | None) -> None:
    if handler is None:
        return
    logger = logging.getLogger(LOGGER)
    logger.removeHandler(handler)
    logger.level, logger.propagate = handler._saved


@contextlib.contextmanager
def _solver_logs_on_stderr(active: bool):
    """With ``-vv`` the solvers print their own logs, some on file descriptor 1: point it
    (and ``sys.stdout``) at stderr while the command runs, so stdout keeps only the result."""
    if not active:
        yield
        return
    try:
        out, err = sys.stdout.fileno(), sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # captured streams without descriptors
        with contextlib.redirect_stdout(sys.stderr):
            yield
        return
    sys.stdout.flush()
    saved = os.dup(out)
    os.dup2(err, out)
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        _flush_c_stdio()
        os.dup2(saved, out)
        os.close(saved)


def _flush_c_stdio() -> None:
    """Flush C's stdio buffers (IPOPT and HiGHS print with printf)."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one stderr line, without the source line Python would print."""
    print(f"uavfog: warning: {category.__name__}: {one_line(message)}", file=sys.stderr)


def _no_warning(*args, **kwargs) -> None:
    """``-q``: warnings are not shown."""


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's final flush cannot raise again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout without a file descriptor (captured)
        pass



if __name__ == "__main__":
    raise SystemExit(main())
