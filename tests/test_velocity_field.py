"""The velocity field of a section (the paper's Fig. 7): the binning against a plain double
loop, and its recorder in an impact."""

import tomllib

import numpy as np
import pytest

from helpers import SMALL_SCENE
from rockimpact.errors import ParameterError
from rockimpact.measure import SectionGrid, section_velocity


def cell_by_cell(grid, position, velocity, mass):
    """The specification, one cell at a time: the grains of the slab inside the cell, their
    momentum over their mass."""
    out = {k: [] for k in ("x", "z", "vx", "vz", "n")}
    for i in range(grid.x_edges.size - 1):
        for j in range(grid.z_edges.size - 1):
            x0, x1 = grid.x_edges[i], grid.x_edges[i + 1]
            z0, z1 = grid.z_edges[j], grid.z_edges[j + 1]
            mine = [g for g in range(len(mass))
                    if abs(position[g, 1]) < grid.half_width
                    and x0 <= position[g, 0] < x1 and z0 <= position[g, 2] < z1]
            m = sum(mass[g] for g in mine)
            out["x"].append(0.5 * (x0 + x1))
            out["z"].append(0.5 * (z0 + z1))
            out["vx"].append(sum(mass[g] * velocity[g, 0] for g in mine) / m if mine else np.nan)
            out["vz"].append(sum(mass[g] * velocity[g, 2] for g in mine) / m if mine else np.nan)
            out["n"].append(len(mine))
    return {k: np.array(v, dtype=float) for k, v in out.items()}


def test_each_cell_carries_its_grains_momentum_over_their_mass():
    rng = np.random.default_rng(7)
    n = 400
    position = rng.uniform([-1.2, -0.5, -1.1], [1.2, 0.5, 0.4], (n, 3))
    velocity = rng.normal(size=(n, 3))
    mass = rng.uniform(0.5, 3.0, n)
    grid = SectionGrid.covering((-1.0, 1.0), (-1.0, 0.3), 0.25, half_width=0.2)
    got, want = section_velocity(grid, position, velocity, mass), cell_by_cell(
        grid, position, velocity, mass)
    for k in want:
        np.testing.assert_allclose(got[k], want[k], rtol=1e-12, atol=1e-15, equal_nan=True)
    assert np.isnan(got["vx"]).any() and (got["n"] > 0).any()  # empty and filled cells
    assert got["n"].sum() < n  # grains outside the slab and the grid are left out
    # a uniform motion is every filled cell's, whatever the masses
    field = section_velocity(grid, position, np.tile([0.3, 0.0, -2.0], (n, 1)), mass)
    filled = field["n"] > 0
    np.testing.assert_allclose(field["vx"][filled], 0.3, rtol=1e-12)
    np.testing.assert_allclose(field["vz"][filled], -2.0, rtol=1e-12)


def test_the_grid_ends_on_its_range_and_refuses_a_bad_cell():
    grid = SectionGrid.covering((-1.0, 1.0), (-1.5, 0.27), 0.135, half_width=0.135)
    assert grid.x_edges[0] == -1.0 and grid.x_edges[-1] == 1.0
    assert grid.z_edges[-1] == pytest.approx(0.27)
    assert np.diff(grid.x_edges) == pytest.approx(np.full(15, 2.0 / 15))  # 14.8 cells: 15
    with pytest.raises(ParameterError, match=r"cell must be positive, got 0 \[m\]"):
        SectionGrid.covering((0, 1), (0, 1), 0.0, half_width=0.1)
    with pytest.raises(ParameterError, match=r"z_range must be \(lo, hi\) with lo < hi"):
        SectionGrid.covering((0, 1), (1, 0), 0.1, half_width=0.1)


def test_field_every_is_checked_and_enters_the_run_key_only_when_used():
    from rockimpact.campaign.spec import run_key
    from rockimpact.scenes.impact import ImpactScene

    plain = ImpactScene()
    assert "field_every" not in plain.identity()
    # the key of the stored reference run (fig03_reference, seed 1) is unchanged
    reference = ImpactScene.from_dict({"scale": "demo", "height": "4.9 m", "seed": 1})
    assert run_key("dem-fe", reference) == "dem-fe-46a4a640e25c5288"
    assert "field_every" in ImpactScene(field_every=0.005).identity()
    assert run_key("dem-fe", ImpactScene(field_every=0.005)) != run_key("dem-fe", plain)
    with pytest.raises(ParameterError, match=r"field_every.*\[s\]"):
        ImpactScene(field_every=-0.005)
    with pytest.raises(ParameterError, match="field_every 0.2 s is longer than the impact"):
        ImpactScene(field_every=0.2, max_time=0.1)


def test_an_impact_records_the_field_at_its_instants(stratum_cache, monkeypatch):
    """Every 5 ms from the launch, at the first step at or after each instant; at 5 ms the
    grains under the block move down, faster than those a box's half-width away."""
    from rockimpact.scenes import impact as im

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    data = {**tomllib.loads(SMALL_SCENE), "theta0": 0.0, "height": 2.0, "max_time": 0.012,
            "field_every": "5 ms"}
    result = im.run(im.ImpactScene.from_dict(data))
    field, block = result.tables["field"], result.tables["block"]
    dt = result.report["dt"]
    launch = block["t"][0] - dt
    grid = im.field_grid(result.prepared.scene)
    cells = (grid.x_edges.size - 1) * (grid.z_edges.size - 1)
    times = np.unique(field["t"])
    assert len(field) == cells * times.size and times.size == 2
    instants = np.array([0.005, 0.010])
    late = times - launch - instants
    assert np.all((late >= -1e-12) & (late < dt)), late
    first = field["t"] == times[0]
    x, z, vz, n = (field[c][first] for c in ("x", "z", "vz", "n"))
    under = (np.abs(x) < 0.1) & (z < 0.0) & (z > -0.25) & (n > 0)  # two cells
    far = (np.abs(x) > 0.35) & (n > 0)
    assert under.sum() == 2 and far.any()
    assert vz[under].mean() < -0.4  # the block entered at 6.3 m/s
    assert np.abs(vz[far]).mean() < 0.25 * abs(vz[under].mean())
