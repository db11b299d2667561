"""Argument parsing shared by subcommands: ``--json``, seeds and ``--option KEY=VALUE``.
The values of a request (scenario files, positions, time limits, options) go to the
request's resolver as typed, with the flags that name them in errors
(``formulations.request``). Commands import this module, never ``compare.cli``."""

from __future__ import annotations

import argparse

from formulations import options as method_options


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    """Every subcommand takes ``--json``: exactly one JSON object on stdout."""
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def add_option_flag(parser: argparse.ArgumentParser, flag: str = "--option", what: str = "the method's") -> None:
    """A repeatable ``KEY=VALUE`` flag setting fields of a settings dataclass (``formulations.options``)."""
    parser.add_argument(flag, action="append", default=[], metavar="KEY=VALUE",
                        help=f"set one of {what} settings (repeatable; dots reach nested ones, e.g. "
                             "termination.patience=3; `uavfog methods` lists them)")


def option_values(items, flag: str = "--option") -> dict:
    """The parsed ``KEY=VALUE`` items of ``flag`` (nested by dots)."""
    return method_options.parse_items(items, flag)


def add_positions(parser: argparse.ArgumentParser, what: str = "UAV position") -> None:
    """``--at X,Y``, once per UAV (a fleet: docs/model.md section 12): the texts go to the
    request as a list (``formulations.positions.positions``)."""
    parser.add_argument("--at", action="append", default=None, metavar="X,Y",
                        help=f"{what} in metres, once per UAV of a fleet (default: the start(s))")


def seed_type(text: str) -> int:
    """``--seed``: an integer >= 0 (what ``numpy.random.default_rng`` accepts)."""
    try:
        seed = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if seed < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return seed


def add_seed(parser) -> None:
    parser.add_argument("--seed", type=seed_type, default=None, help="random seed >= 0 (default: fresh entropy)")
