"""Every example runs at smoke size and says something physical: each has its own check
here, and an example without one fails."""

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = {p.stem: p for p in sorted((Path(__file__).parents[1] / "examples").glob("plot_*.py"))}
SMOKE_AT_START = os.environ.get("ROCKIMPACT_SMOKE")
CHECKS = {}


def check(stem):
    """Register the physical check of the example ``stem``."""
    def register(func):
        CHECKS[stem] = func
        return func
    return register


def _load(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def registry():
    """The far-field backends registered now; the ones an example adds are removed after it."""
    from rockimpact.farfield import far_field_names, unregister_far_field

    before = far_field_names()
    yield
    for name in set(far_field_names()) - set(before):
        unregister_far_field(name)


@pytest.mark.parametrize("stem", sorted(EXAMPLES))
def test_example(stem, monkeypatch, stratum_cache, registry):
    assert stem in CHECKS, f"examples/{stem}.py has no physical check in tests/test_examples.py"
    monkeypatch.setenv("ROCKIMPACT_SMOKE", "1")
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    CHECKS[stem](_load(EXAMPLES[stem]))


def test_every_example_has_a_check_and_every_check_an_example():
    assert EXAMPLES and set(CHECKS) == set(EXAMPLES)


def test_the_examples_leave_the_environment_and_the_registry_as_they_found_them():
    """Runs after the examples (file order): the smoke flag they ran under is gone again, so
    later tests run at full size, and the far-field backend an example registered is gone."""
    from rockimpact.farfield import far_field_names

    assert os.environ.get("ROCKIMPACT_SMOKE") == SMOKE_AT_START
    assert far_field_names() == ["fe", "fd", "rigid"]


@check("plot_01_two_grain_collision")
def _two_grains(m):
    assert m.force.max() == pytest.approx(m.F_MAX, rel=1e-2)


@check("plot_02_block_drop")
def _block_drop(m):
    assert m.summary.a_z_peak_g > 5.0 and m.summary.u_z_max > 0.02


@check("plot_03_stratum_rebound")
def _stratum_rebound(m):
    """After the block leaves, the upper layer rises and decelerates (about g in free
    flight; the smoke scene's thin layer is still partly held), and the coordination under
    the block falls well below its start."""
    assert m.left and m.rise.max() > 0 and m.velocity[0] > 0
    assert 3.0 < m.deceleration < 12.0
    assert np.min(m.coordination) < 0.5 * m.coordination[0]


@check("plot_04_custom_contact_law")
def _custom_contact_law(m):
    """The cohesive law's collision lasts and overlaps as the analytic solution says, on
    both backends, and the grains leave at about the speed they came (no dissipation; the
    pull that jumps on at touch costs an error of order dt, 0.3 % here)."""
    for backend in ("numba", "numpy"):
        duration, overlap, exit_speed = m.results[backend]
        assert duration == pytest.approx(m.DURATION, rel=1e-2)
        assert overlap == pytest.approx(m.OVERLAP, rel=1e-2)
        assert exit_speed == pytest.approx(m.V0, rel=1e-2)
    numba_run, numpy_run = m.results["numba"], m.results["numpy"]
    assert numba_run == pytest.approx(numpy_run, rel=1e-9)  # one law, two backends
    assert numba_run[0] > 1.1 * m.DURATION_WITHOUT_COHESION  # the cohesion holds them longer


@check("plot_05_custom_far_field")
def _custom_far_field(m):
    """The spring foundation carries the settled stratum (its spring balances the grains'
    load on the floor), takes energy from the impact into its dashpot, and the coupled
    ledger closes."""
    assert m.settled_balance < 0.02
    assert m.result.report["energy"]["radiated"] > 0
    assert abs(m.result.summary.energy_error) < 0.02
    assert m.result.summary.a_z_peak_g > 1.0


@check("plot_06_paper_campaigns")
def _paper_campaigns(m):
    """Drawn from the stored tables: the peak deceleration and the penetration grow with
    the fall height (the paper's Fig. 6), and with the inclination a_z,peak falls while
    a_x,peak stands above the vertical impact's (its Sect. 6); every point holds all its
    packings. The velocity field and the trajectory as the paper describes them (its Figs. 7
    and 11), and the trend of its Fig. 15."""
    assert np.all(np.diff(m.a) > 0) and np.all(np.diff(m.u) > 0)
    # the stiffer reading decelerates harder and penetrates less at every height
    assert np.all(m.a_stiff > m.a) and np.all(m.u_stiff < m.u)
    assert m.heights[0]["n"] == 3 and m.n_reference == 5
    a_z = m.column(m.inclined, "a_z_peak_g_mean")
    a_x = m.column(m.inclined, "a_x_peak_g_mean")
    assert np.all(np.diff(a_z) < 0) and np.all(a_x[1:] > 2 * a_x[0])
    assert 1e6 < m.plate_modulus < 1e8  # a plate-load modulus of a soil [Pa]
    # under the block the stress path turns towards the active state, beside it towards
    # the passive one (the paper's Fig. 8): sigma_x passes sigma_z there, from a k below
    # one at the first sample (1 ms, near the strata's K0 of 0.9); the coordination under
    # the block falls
    for reading in ("90 MPa", "190 MPa", "paper scale"):
        assert m.under_k_min[reading] < 0.6 < m.beside_k_start[reading] < 1.0 \
            < m.beside_k_max[reading]
    for reading in ("90 MPa", "190 MPa"):
        assert max(m.coordination_min[reading].values()) < 4.0
    # the velocity field (Fig. 7): the grains under the block move down with it at 5 ms,
    # those beside it near the surface move up at 10 ms
    assert max(m.under_vz_5ms) < -1.0 and min(m.beside_vz_10ms) > 0.05
    # the trajectory (Fig. 11) deflects further the more the launch is inclined
    for deflection in m.deflection.values():
        assert np.all(np.diff(deflection) > 0) and deflection[0] < 0.01
    # crushable grains (Fig. 15, crushing.md's T14): at the three highest H the crushable
    # peak lies below the unbreakable one and nearer Labiouse's; more grains break higher
    rigid, crushable = m.crushing_peaks[0][-3:], m.crushing_peaks[1][-3:]
    assert np.all(crushable < rigid)
    assert np.all(np.abs(crushable - m.labiouse_g[-3:]) < np.abs(rigid - m.labiouse_g[-3:]))
    assert np.all(np.diff(list(m.breaks.values())) > 0)


@check("plot_07_grain_crushing")
def _grain_crushing(m):
    """The grain carries Hertz's force up to the analytic F_lim and no further (it breaks at
    the first step past it), into 14 fragments keeping 52 % of its mass; what the fines
    took is booked. The ledger closes to 1 % of what the break released: the fragments'
    contacts start at a finite overlap at rest, and the first step's dashpots book that
    jump to first order (0.24 % at safety 0.1, 1.0 % at 0.2)."""
    assert m.PEAK == pytest.approx(m.F_LIM, rel=5e-3) and m.PEAK >= m.F_LIM * (1 - 1e-3)
    assert m.report["breaks"] == 1 and len(m.sim.particles) == 1 + 14
    assert m.report["fines_fraction"] == pytest.approx(1 - 2341 / 4500, rel=1e-6)
    assert m.report["breakage_energy"] > 0
    assert abs(m.sim.energy().error) < 1e-2 * m.report["breakage_energy"]
