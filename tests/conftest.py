"""Shared fixtures: the shared/ folder beside the repository and seeded scenarios."""

from pathlib import Path

import pytest

from formulations import scenario as sc

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
MOVINGAI = SHARED / "data" / "movingai"


@pytest.fixture(scope="session")
def movingai_dir() -> Path:
    assert MOVINGAI.is_dir(), f"shared data not found at {MOVINGAI}"
    return MOVINGAI


def make_scenario(preset: str, seed: int, **overrides):
    return sc.generate(sc.preset_params(preset, overrides or None), seed, preset=preset)
