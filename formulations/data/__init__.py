"""Data shipped with uavfog: the Moving AI street maps (``movingai/``, see its README).

``movingai_map("Boston_0_256")`` and ``movingai_scen(...)`` give the installed files' paths,
so tests, benchmarks, figures and examples read them from the package, never from outside;
``shipped_map`` resolves what a user types on the command line (``Boston_0_256`` or
``Boston_0_256.map``) to the shipped file.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: Names of the shipped maps (file stems), smallest first.
MAPS = ("Berlin_0_256", "Boston_0_256", "London_0_256", "Paris_0_256", "Berlin_0_512", "Boston_0_1024")


def movingai_dir() -> Path:
    """The folder holding the shipped ``.map`` and ``.map.scen`` files."""
    return Path(str(resources.files(__package__) / "movingai"))


def movingai_map(name: str) -> Path:
    """Path of the shipped map ``name`` (a stem of ``MAPS``, e.g. ``"Boston_0_256"``)."""
    if name not in MAPS:
        raise KeyError(f"unknown Moving AI map {name!r} (shipped: {', '.join(MAPS)})")
    return movingai_dir() / f"{name}.map"


def movingai_scen(name: str) -> Path:
    """Path of the scenario file of the shipped map ``name``."""
    return movingai_map(name).with_name(f"{name}.map.scen")


def shipped_map(name: str | Path) -> Path | None:
    """The shipped map a bare name stands for (``Boston_0_256`` or ``Boston_0_256.map``, no
    folder part), else None."""
    text = str(name)
    stem = text.removesuffix(".map")
    return movingai_map(stem) if stem in MAPS and Path(text).name == text else None
