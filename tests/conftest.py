"""Shared fixtures: the Moving AI maps shipped in the package and seeded scenarios."""

from pathlib import Path

import pytest

from formulations.core import scenario as sc
from formulations.data import movingai_dir as installed_maps

MOVINGAI = installed_maps()


@pytest.fixture(scope="session")
def movingai_dir() -> Path:
    assert MOVINGAI.is_dir(), f"Moving AI maps not installed at {MOVINGAI}"
    return MOVINGAI


def make_scenario(preset: str, seed: int, **overrides):
    return sc.generate(sc.preset_params(preset, overrides or None), seed, preset=preset)
