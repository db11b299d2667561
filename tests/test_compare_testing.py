"""compare.testing itself (docs/plugins.md): its scenario factory does what its arguments
say, and its assertions fail with AssertionError, never another exception, on a bad result."""

import math
from dataclasses import replace

import numpy as np
import pytest

import compare.testing as t
from formulations.core.result import SolveResult


def test_make_scenario_fixes_eps_when_given():
    """``eps=`` fixes the weight (as ``--set eps=`` does); without it the weight is drawn."""
    drawn = t.make_scenario("small", 1)
    fixed = t.make_scenario("small", 1, eps=0.123)
    assert fixed.params.eps == 0.123 and drawn.params.eps != 0.123
    assert np.array_equal(fixed.s, drawn.s) and np.array_equal(fixed.mds, drawn.mds)  # the same world
