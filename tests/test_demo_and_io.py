"""The demo scene at smoke size, and the results file."""

import math

import numpy as np
import pytest

from rockimpact.io import read_results, write_results
from rockimpact.scenes import drop


@pytest.fixture(scope="module")
def short_drop():
    scene = drop.DropScene(height=4.9, settle_time=0.0, max_time=0.012)
    return scene, drop.run(scene)


def test_demo_block_decelerates_into_the_bed(short_drop):
    """12 ms of the demo: the block is slowed by the grains (a_z > 5 g, its vertical speed
    falls by more than g t would add), it penetrates, and the ledger closes."""
    scene, run = short_drop
    block, energy, summary = run.block, run.energy, run.summary
    v0 = math.sqrt(2 * 9.81 * scene.height)
    assert block["vz"][0] == pytest.approx(-v0, rel=1e-3)
    assert summary.a_z_peak_g > 5.0
    assert block["vz"][-1] > -v0 + 0.5
    assert 0.02 < summary.u_z_max < v0 * 0.012
    assert abs(summary.energy_error) < 1e-3
    assert np.all(np.diff(energy["friction"]) >= -1e-12)  # friction only dissipates


def test_results_file_round_trips(short_drop, tmp_path):
    scene, run = short_drop
    block, summary = run.block, run.summary.as_dict()
    summary = {k: v for k, v in summary.items() if v is not None}
    path = write_results(tmp_path / "run.h5", {"block": block, "energy": run.energy},
                         drop.scene_dict(scene), seed=7, summary=summary)
    back = read_results(path)
    assert back["scene"]["height"] == scene.height
    assert back["attrs"]["seed"] == 7
    assert "numba_version" in back["attrs"]
    assert np.array_equal(back["block"]["az"], block["az"])
    assert back["summary"]["a_z_peak_g"] == summary["a_z_peak_g"]


def test_demo_figure(short_drop, tmp_path):
    _, run = short_drop
    drop.plot(run.block, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000
