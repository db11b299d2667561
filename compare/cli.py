"""The ``uavfog`` command line (docs/interface.md).

Each subcommand lives in its own module under ``compare/commands/`` with a
``register(subparsers)`` function that adds its parser and sets ``func(args) -> dict``;
``main`` prints the returned object as JSON (``--json``) or as text, and maps the
project's exceptions to the exit codes of docs/interface.md: 2 bad input, 3 infeasible or no
path, 1 internal error, each with a one-line message on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import warnings

from formulations.core.errors import InputError, UavfogError
from formulations.core.result import json_value

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = (
    "compare.commands.scenario",
    "compare.commands.evaluate",
    "compare.commands.solve",
    "compare.commands.plan",
    "compare.commands.mission",
    "compare.commands.reproduce",
    "compare.commands.bench",
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as an InputError (exit 2, one line)."""

    def error(self, message):
        raise InputError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="uavfog", description="UAV-assisted fog computing: paper methods and certified bounds")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    """Every subcommand takes ``--json``: exactly one JSON object on stdout."""
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def print_result(obj: dict, as_json: bool) -> None:
    if as_json:
        json.dump(json_value(obj), sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        for key, value in obj.items():
            if isinstance(value, (list, dict)) and len(json.dumps(json_value(value))) > 120:
                value = f"<{type(value).__name__} of {len(value)}>"
            print(f"{key}: {value}")


def main(argv: list[str] | None = None) -> int:
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            args = build_parser().parse_args(argv)
            result = args.func(args)
            print_result(result, getattr(args, "json", False))
            sys.stdout.flush()
        return 0
    except BrokenPipeError:  # the reader closed stdout early (``uavfog ... | head``): stop quietly
        _silence_stdout()
        return 0
    except RecursionError:
        print("uavfog: error: input nested too deeply", file=sys.stderr)
        return 2
    except UavfogError as exc:
        print(f"uavfog: error: {_one_line(exc)}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("uavfog: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal error: still one line, exit 1
        print(f"uavfog: internal error: {type(exc).__name__}: {_one_line(exc)}", file=sys.stderr)
        return 1


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one stderr line, without the source line Python would print."""
    print(f"uavfog: warning: {category.__name__}: {_one_line(message)}", file=sys.stderr)


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's final flush cannot raise again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout without a file descriptor (captured)
        pass


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":
    raise SystemExit(main())
