"""Argument parsing shared by subcommands: ``--json``, scenario files, positions, seeds,
time limits and ``--option KEY=VALUE`` (``compare.options``). Commands import this module,
never ``compare.cli``."""

from __future__ import annotations

import argparse
import math
import time
from contextlib import contextmanager

import numpy as np

from compare import actions
from compare import options as method_options
from formulations.core.errors import InputError
from formulations.core.jsonfile import OutOfTime
from formulations.core.model import Scenario
from formulations.core.termination import check_time_limit


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    """Every subcommand takes ``--json``: exactly one JSON object on stdout."""
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def add_option_flag(parser: argparse.ArgumentParser, flag: str = "--option", what: str = "the method's") -> None:
    """A repeatable ``KEY=VALUE`` flag setting fields of a settings dataclass (``compare.options``)."""
    parser.add_argument(flag, action="append", default=[], metavar="KEY=VALUE",
                        help=f"set one of {what} settings (repeatable; dots reach nested ones, e.g. "
                             "termination.patience=3; `uavfog methods` lists them)")


def option_values(items, flag: str = "--option") -> dict:
    """The parsed ``KEY=VALUE`` items of ``flag`` (nested by dots)."""
    return method_options.parse_items(items, flag)


def time_left(args, flag: str = "--time-limit") -> float | None:
    """What is left of ``args.time_limit`` (``flag``) after what the command has spent since
    ``args.started`` (``time.monotonic``; the process start, ``compare.cli.process_start``):
    what the method or mission gets, so the whole call ends within the limit
    (docs/interface.md "Time limits"). None without a limit; InputError when nothing is left."""
    limit = check_time_limit(args.time_limit, flag)
    if limit is None:
        return None
    spent = time.monotonic() - args.started
    if spent >= limit:
        raise InputError(f"{flag}: the {limit:g} s were spent before the method could start ({spent:.3g} s since "
                         "the process started: start-up, imports, reading the input); raise the limit")
    return limit - spent


@contextmanager
def option(name: str):
    """Report a library ``InputError`` as an error of command-line option ``name``."""
    try:
        yield
    except InputError as exc:
        raise InputError(f"{name}: {exc}") from None


def load_scenario(path: str, args=None) -> Scenario:
    """A scenario file (a Moving AI map is refused, naming the commands that take one); with
    ``args`` of a command that has ``--time-limit``, read within what is left of it
    (``time_left``), else refused naming the limit."""
    limit = None if args is None else time_left(args)
    try:
        return actions.load_scenario(path, time_limit=limit)
    except OutOfTime as exc:
        raise OutOfTime(f"--time-limit {args.time_limit:g} s: {exc}; raise the limit") from None


def add_positions(parser, what: str) -> None:
    """``--at X,Y``, once per UAV (a fleet: docs/model.md section 11)."""
    parser.add_argument("--at", action="append", default=None, metavar="X,Y",
                        help=f"{what} in metres, once per UAV of a fleet (default: the start(s))")


def parse_positions(texts: list[str] | None, option: str, scenario: Scenario) -> np.ndarray | None:
    """The ``x,y`` texts of a repeated option as the checked UAV position(s)
    (``compare.actions.check_positions``: one per UAV); None when the option is absent."""
    if texts is None:
        return None
    return actions.check_positions(scenario, [parse_point(text, option) for text in texts], option)


def parse_point(text: str | None, option: str, scenario: Scenario | None = None) -> np.ndarray | None:
    """``x,y`` -> array; with a scenario, checks that the point lies in the area and a free cell."""
    if text is None:
        return None
    parts = text.split(",")
    try:
        point = np.array([float(v) for v in parts], dtype=float)
    except ValueError:
        point = np.zeros(0)
    if point.shape != (2,) or not all(math.isfinite(v) for v in point):
        raise InputError(f"{option}: expected two numbers 'x,y', got {text!r}")
    return point if scenario is None else actions.check_point(scenario, point, option)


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
