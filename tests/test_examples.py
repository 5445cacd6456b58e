"""Every example runs at smoke size and says something physical."""

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = sorted((Path(__file__).parents[1] / "examples").glob("plot_*.py"))


def _load(path):
    os.environ["ROCKIMPACT_SMOKE"] = "1"
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_there_are_examples():
    assert len(EXAMPLES) >= 3


def test_two_grain_collision_example():
    m = _load(EXAMPLES[0])
    assert m.force.max() == pytest.approx(m.F_MAX, rel=1e-2)


def test_block_drop_example():
    m = _load(EXAMPLES[1])
    assert m.summary.a_z_peak_g > 5.0 and m.summary.u_z_max > 0.02


def test_stratum_rebound_example(stratum_cache, monkeypatch):
    """After the block leaves, the upper layer rises and decelerates (about g in free
    flight; the smoke scene's thin layer is still partly held), and the coordination under
    the block falls well below its start."""
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    m = _load(EXAMPLES[2])
    assert m.left and m.rise.max() > 0 and m.velocity[0] > 0
    assert 3.0 < m.deceleration < 12.0
    assert np.min(m.coordination) < 0.5 * m.coordination[0]
