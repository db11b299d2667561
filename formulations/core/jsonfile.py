"""Reading input files: strict UTF-8 text and strict JSON (docs/interface.md "Input files").

Every problem is an ``InputError`` (exit code 2) naming the file: an unreadable file, bytes
that are not UTF-8, text that is not JSON, a key repeated inside one object (JSON allows
it, but the later value would silently win), the non-standard constants ``NaN`` and
``Infinity``, and nesting too deep for the parser. ``load_json(..., time_limit=S)`` stops
reading at ``S`` seconds (checked at every JSON object the parser builds) with an
``OutOfTime`` (``formulations.core.deadline``, an ``InputError`` too): a file too large to read within a command's time limit is refused
within it (docs/interface.md "Time limits").
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from formulations.core.deadline import OutOfTime
from formulations.core.errors import InputError


def read_text(path: str | Path, what: str) -> str:
    """The file's text, decoded as UTF-8; InputError naming ``what`` (e.g. "scenario") otherwise."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: {what} is not UTF-8 text (byte {exc.start})") from None


def parse_json(text: str, source: str, *, deadline: float | None = None):
    """``json.loads`` that rejects repeated keys, NaN/Infinity and deep nesting (InputError);
    an integer literal too long for float64 becomes a float (``inf`` beyond 1.8e308), so
    the range checks reject it with their own message. ``deadline`` (``time.monotonic``
    time): ``OutOfTime`` once it has passed (checked at every object)."""
    try:
        return loads(text, deadline=deadline)
    except OutOfTime:
        raise
    except json.JSONDecodeError as exc:
        raise InputError(f"{source}: not valid JSON: {exc.msg} at line {exc.lineno}") from None
    except RecursionError:
        raise InputError(f"{source}: not valid JSON: nested too deeply") from None
    except ValueError as exc:
        raise InputError(f"{source}: not valid JSON: {exc}") from None


def loads(text: str, *, deadline: float | None = None):
    """The strict parse of ``parse_json`` without the error translation (ValueError)."""
    hook = _unique_keys if deadline is None else _unique_keys_until(deadline)
    return json.loads(text, object_pairs_hook=hook, parse_constant=_no_constant, parse_int=_int)


def _int(digits: str):
    """An integer literal; beyond float64's range a float (an inf) rather than a huge int."""
    return int(digits) if len(digits.lstrip("-")) <= 300 else float(digits)


def load_json(path: str | Path, what: str, *, time_limit: float | None = None):
    """Read and parse a JSON input file (``read_text`` then ``parse_json``); with
    ``time_limit`` (seconds), ``OutOfTime`` naming the file once reading it has taken longer."""
    if time_limit is None:
        return parse_json(read_text(path, what), str(path))
    deadline = time.monotonic() + time_limit
    try:
        text = read_text(path, what)
        _check_deadline(deadline)
        return parse_json(text, str(path), deadline=deadline)
    except OutOfTime:
        raise OutOfTime(f"{path}: the {what} could not be read within {time_limit:.3g} s") from None


def _unique_keys(pairs: list) -> dict:
    out = dict(pairs)
    if len(out) < len(pairs):
        seen = set()
        for key, _ in pairs:
            if key in seen:
                raise ValueError(f"key {key!r} appears twice in one object")
            seen.add(key)
    return out


def _unique_keys_until(deadline: float):
    """``_unique_keys`` that first raises ``OutOfTime`` once ``deadline`` has passed."""
    def hook(pairs: list) -> dict:
        _check_deadline(deadline)
        return _unique_keys(pairs)

    return hook


def _check_deadline(deadline: float) -> None:
    if time.monotonic() > deadline:
        raise OutOfTime("out of time")


def _no_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")
