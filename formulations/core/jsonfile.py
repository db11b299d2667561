"""Reading input files: strict UTF-8 text and strict JSON (docs/interface.md "Input files").

Every problem is an ``InputError`` (exit code 2) naming the file: an unreadable file, bytes
that are not UTF-8, text that is not JSON, a key repeated inside one object (JSON allows
it, but the later value would silently win), the non-standard constants ``NaN`` and
``Infinity``, and nesting too deep for the parser.
"""

from __future__ import annotations

import json
from pathlib import Path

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


def parse_json(text: str, source: str):
    """``json.loads`` that rejects repeated keys, NaN/Infinity and deep nesting (InputError);
    an integer literal too long for float64 becomes a float (``inf`` beyond 1.8e308), so
    the range checks reject it with their own message."""
    try:
        return loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{source}: not valid JSON: {exc.msg} at line {exc.lineno}") from None
    except RecursionError:
        raise InputError(f"{source}: not valid JSON: nested too deeply") from None
    except ValueError as exc:
        raise InputError(f"{source}: not valid JSON: {exc}") from None


def loads(text: str):
    """The strict parse of ``parse_json`` without the error translation (ValueError)."""
    return json.loads(text, object_pairs_hook=_unique_keys, parse_constant=_no_constant, parse_int=_int)


def _int(digits: str):
    """An integer literal; beyond float64's range a float (an inf) rather than a huge int."""
    return int(digits) if len(digits.lstrip("-")) <= 300 else float(digits)


def load_json(path: str | Path, what: str):
    """Read and parse a JSON input file (``read_text`` then ``parse_json``)."""
    return parse_json(read_text(path, what), str(path))


def _unique_keys(pairs: list) -> dict:
    out = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"key {key!r} appears twice in one object")
        out[key] = value
    return out


def _no_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")
