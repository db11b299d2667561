"""Shared fixtures: the Moving AI maps shipped in the package. (Scenarios come from
``compare.testing.make_scenario``, helpers from ``tests/support.py``.)"""

from pathlib import Path

import pytest

from tests.support import MOVINGAI


@pytest.fixture(scope="session")
def movingai_dir() -> Path:
    assert MOVINGAI.is_dir(), f"Moving AI maps not installed at {MOVINGAI}"
    return MOVINGAI
