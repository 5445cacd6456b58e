"""Strata: grain-size distributions, measurement spheres, pluviation, density control."""

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from rockimpact import At, LinearCoulomb, ParameterError, ParticleState, Simulation, box_planes
from rockimpact.generate.psd import PSD, realised
from rockimpact.measure.sphere import lens_volume, measure_sphere


@pytest.mark.parametrize("d50, cu", [(0.09, 1.5), (0.09, 1.25), (0.02, 2.0), (0.5, 4.0)])
def test_psd_statistics_on_large_samples(d50, cu):
    """D50 and Cu of 200k grains drawn by mass within 2 % of what was asked."""
    psd = PSD(d50, cu)
    assert psd.passing(0.5) == pytest.approx(d50)
    assert psd.passing(0.6) / psd.passing(0.1) == pytest.approx(cu)
    got = realised(psd.sample(200_000, seed=1))
    assert got["d50"] == pytest.approx(d50, rel=2e-2)
    assert got["cu"] == pytest.approx(cu, rel=2e-2)


def test_psd_matches_the_benchmark_bed_and_is_seeded():
    psd = PSD(0.09, 1.5)
    assert (psd.d_min, psd.d_max) == (pytest.approx(0.0579, abs=1e-4), pytest.approx(0.1221, abs=1e-4))
    assert np.array_equal(psd.sample(100, 7), psd.sample(100, 7))
    assert not np.array_equal(psd.sample(100, 7), psd.sample(100, 8))
    d = psd.sample_volume(2.0, seed=3)
    assert math.pi / 6 * np.sum(d**3) == pytest.approx(2.0, rel=1e-3)


@pytest.mark.parametrize("d50, cu, match", [(0.09, 0.9, r"cu must lie in \(1, 6\).*got 0.9 \[-\].*impossible"),
                                            (0.0, 1.5, r"d50 must be positive.*\[m\]"),
                                            (0.09, 7.0, r"cu must lie in \(1, 6\)")])
def test_bad_psd_input(d50, cu, match):
    with pytest.raises(ParameterError, match=match):
        PSD(d50, cu)


def test_lens_volume():
    r, R = 0.3, 1.0
    assert lens_volume(0.0, R, r) == pytest.approx(4 / 3 * math.pi * r**3)
    assert lens_volume(1.5, R, r) == 0.0
    # a grain centred on the surface of a large sphere: very nearly half inside
    assert lens_volume(1e3 * R, 1e3 * R, R) == pytest.approx(2 / 3 * math.pi * R**3, rel=1e-3)
    # Monte Carlo check of a partial lens
    rng = np.random.default_rng(0)
    pts = rng.uniform(-r, r, size=(400_000, 3))
    pts = pts[np.linalg.norm(pts, axis=1) < r] + [0.9, 0, 0]
    frac = np.mean(np.linalg.norm(pts, axis=1) < R)
    assert lens_volume(0.9, R, r) == pytest.approx(frac * 4 / 3 * math.pi * r**3, rel=1e-2)


def test_measurement_sphere_gives_lithostatic_stress_in_a_frictionless_column():
    """A simple-cubic stack of equal grains settled under gravity between frictionless
    walls: sigma_zz in the sphere is -rho_b g (z_top - z) within 3 %, the
    horizontal stresses vanish (no lateral contacts), two contacts per grain (the one above
    and the one below), porosity 1 - pi/6."""
    d, n_side, layers = 0.1, 10, 12
    g = np.arange(n_side) * 1.001 * d + d / 2  # columns a hair apart: no lateral contacts
    z = np.arange(layers) * d + d / 2
    x = np.stack(np.meshgrid(g, g, z, indexing="ij"), -1).reshape(-1, 3)
    p = ParticleState.spheres(x, 0.5 * d, 2690.0, rotation=False)
    law = LinearCoulomb(kn=8.1e6, friction=0.0, restitution=0.05)
    sim = Simulation(p, law, planes=box_planes((0, 0, 0), (1.01, 1.01, 2.0)), safety=0.1,
                     max_initial_overlap=0.01)
    sim.run(until=At(seconds=0.3))
    assert sim.energy().kinetic < 1e-5 * sim.energy().elastic  # at rest
    centre = (0.5, 0.5, 0.6)
    m = measure_sphere(sim.particles, sim.contacts, centre, 0.35)
    # the grains counted are those whose centres are inside: their mass over V is the
    # sphere's bulk density and their mean height the depth the law refers to
    q = sim.particles
    inside = np.linalg.norm(q.position - centre, axis=1) < 0.35
    rho_b = q.mass[inside].sum() / (4 / 3 * math.pi * 0.35**3)
    z_mean = q.position[inside, 2].mean()
    top = float(np.max(q.position[:, 2] + q.radius))
    assert m.stress[2, 2] == pytest.approx(-rho_b * 9.81 * (top - z_mean), rel=3e-2)
    assert abs(m.stress[0, 0]) < 1e-3 * abs(m.stress[2, 2])
    assert m.porosity == pytest.approx(1 - math.pi / 6, abs=0.02)
    assert m.coordination == pytest.approx(2.0, abs=0.2)  # stacked columns: one above, one below


@pytest.fixture(scope="module")
def small_packing():
    from rockimpact.generate.pluviation import Pluviation

    plu = Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17), friction=0.3)
    return plu, plu.generate(seed=4)


def test_pluviation_gives_a_settled_physical_packing(small_packing):
    """Grains rained into a small box: no overlap above 1 % of the smaller radius, a solid
    fraction in the physical range (below 0.67 for Cu <= 2), everything inside the box, a
    positive K0 and a mechanically stable coordination."""
    _, (packing, report) = small_packing
    from rockimpact.dem.reference import build_pairs

    offsets, partners = build_pairs(packing.position, packing.radius, None, None, None, None, 0.0)
    rows = np.repeat(np.arange(len(packing)), np.diff(offsets))
    gap = np.linalg.norm(packing.position[partners] - packing.position[rows], axis=1)
    overlap = packing.radius[rows] + packing.radius[partners] - gap
    assert np.max(overlap / np.minimum(packing.radius[rows], packing.radius[partners])) < 0.01
    assert 0.5 < report.solid_fraction < 0.67
    assert report.void_ratio == pytest.approx(report.porosity / (1 - report.porosity))
    assert report.density == pytest.approx(2690 * report.solid_fraction)
    assert 0.2 < report.k0 < 1.5 and report.coordination > 3.5
    assert np.all(packing.position[:, 2] + packing.radius <= 0.17 + 1e-12)
    assert report.d50 == pytest.approx(0.03, rel=0.05) and report.seed == 4


def test_pluviation_is_deterministic_for_a_seed(small_packing):
    plu, (packing, report) = small_packing
    again, report2 = plu.generate(seed=4)
    assert np.array_equal(again.position, packing.position)
    assert report2.void_ratio == report.void_ratio


def test_a_pluviation_is_reproduced_bit_for_bit_whatever_the_thread_count(small_packing):
    """The same seed on the same machine gives the same packing, to the last bit, on one
    thread as on all: no parallel reduction feeds back into the motion (docs: strata,
    Reproducibility)."""
    import numba

    plu, (packing, report) = small_packing
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        again, report1 = plu.generate(seed=4)
    finally:
        numba.set_num_threads(threads)
    assert np.array_equal(again.position, packing.position)
    assert report1.void_ratio == report.void_ratio and report1.steps == report.steps


def test_the_hoppers_waiting_grains_enter_the_simulation_before_their_release(monkeypatch):
    """The lattice's upper layers wait outside the simulation: at every release test, before
    the queue's grains are admitted, none of them is due yet (its bottom above the release
    height), the grains in the simulation and in the queue are all the grains, and the
    queue is emptied."""
    from rockimpact.generate import pluviation as pl

    counts, margins = [], []
    admit = pl._Hopper._admit

    def checked(hopper, sim, release_height):
        if len(hopper.queue):
            margins.append(hopper.queued_bottoms(sim.time).min() - release_height)
        admit(hopper, sim, release_height)
        counts.append((len(sim.particles) + len(hopper.queue), len(hopper.queue)))

    monkeypatch.setattr(pl._Hopper, "_admit", checked)
    plu = pl.Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17), rain_stiffness=0.25)
    plu.generate(seed=2)
    n = len(plu.psd.sample_volume(1.05 * 0.64 * 0.2 * 0.2 * 0.17, np.random.default_rng(2)))
    assert len(margins) > 10  # grains did wait
    assert min(margins) > 0.0
    assert {total for total, _ in counts} == {n}
    assert counts[-1][1] == 0


def _stiffened_column(n, doubling):
    """A frictionless column of ``n`` grains of 0.1 m settled at a quarter of its stiffness,
    then stiffened by the pluviation's lock, doubling every ``doubling`` [s] (None: its
    rule): (simulation, lock, time the stiffening began, largest kinetic energy over the
    elastic energy at the start)."""
    from rockimpact.generate.pluviation import _Lock, doubling_time

    d = 0.1
    x = np.column_stack([np.full(n, 0.05), np.full(n, 0.05), d / 2 + d * np.arange(n)])
    p = ParticleState.spheres(x, 0.5 * d, 2690.0, rotation=False)

    def law_at(s):
        return LinearCoulomb(kn_over_d=s * 90e6, friction=0.0, restitution=0.5,
                             dashpot="half-step")

    sim = Simulation(p, law_at(0.25), planes=box_planes((0, 0, 0), (0.1001, 0.1001, 10.0)),
                     safety=0.7, max_initial_overlap=0.01)
    sim.run(until=At(seconds=3.0))
    elastic = sim.elastic_energy()
    assert sim.energy().kinetic < 1e-3 * elastic  # settled

    class Empty:
        done = True

    doubling = doubling_time(n * d, sim.law, sim.particles) if doubling is None else doubling
    lock = _Lock(Empty(), 1e-9, 0.35, law_at, 0.25, 0.7, doubling_time=doubling)
    sim.operations.append(lock)
    start, kinetic = sim.time, 0.0
    while lock.time is None:
        sim.run(until=At(step=sim.step + 10))
        kinetic = max(kinetic, sim.energy().kinetic)
        assert sim.time < start + 20.0, "the lock never fired"
    return sim, lock, start, kinetic / elastic, doubling


def test_stiffening_a_settled_column_is_nearly_quasi_static():
    """A frictionless column of 20 equal grains settled at a quarter of its stiffness, then
    stiffened by the pluviation's lock and its friction raised: the step returns to the
    full law's, each contact's overlap to its static value (the weight above over the full
    stiffness, within 1 %), and the kinetic energy stays below 2 % of the elastic energy
    the springs held; at a quarter of the doubling time it reaches 5 % and more."""
    from rockimpact.dem.checks import time_step_limits

    n, d, kappa = 20, 0.1, 90e6
    sim, lock, start, shaken, doubling = _stiffened_column(n, None)
    assert lock.stiff_time - start == pytest.approx(2 * doubling, rel=0.1)  # two doublings
    full = LinearCoulomb(kn_over_d=kappa, friction=0.35, restitution=0.5, dashpot="half-step")
    assert sim.law == full
    assert sim.dt == pytest.approx(0.7 * min(time_step_limits(full, sim.particles).values()))
    assert shaken < 2e-2
    q = sim.particles
    z = np.sort(q.position[:, 2])
    weight_above = q.mass[0] * 9.81 * np.arange(n - 1, 0, -1)
    assert d - np.diff(z) == pytest.approx(weight_above / (kappa * d), rel=1e-2)  # k = (K_n/D) d
    assert _stiffened_column(n, 0.25 * doubling)[3] > 5e-2


def test_a_soft_rain_takes_fewer_steps_and_ends_at_the_laws_stiffness():
    """At a quarter of the stiffness the rain's step is twice as long: a frictionless rain
    (the paper's dense stratum) takes under 0.8 of the steps at full stiffness, the
    contacts reach the law's stiffness before the friction is raised, and the void ratio
    is the full-stiffness one's within 0.02 (one seed of a small box), and the run never
    ends before the contacts are stiff again; the full-stiffness rain keeps the cache key
    of algorithm 4's packings."""
    from rockimpact.generate.pluviation import Pluviation

    full = Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17))
    soft = replace(full, rain_stiffness=0.25)
    assert "rain_stiffness" not in full.parameters() and full.parameters()["algorithm"] == 4
    assert soft.parameters()["rain_stiffness"] == 0.25
    (_, hard), (_, gentle) = full.generate(seed=4), soft.generate(seed=4)
    assert gentle.steps < 0.8 * hard.steps
    assert gentle.stiff_time < gentle.lock_time < gentle.settling_time
    assert hard.stiff_time <= hard.lock_time
    assert gentle.void_ratio == pytest.approx(hard.void_ratio, abs=0.02)
    # a settling criterion met before the contacts are stiff again does not end the run
    _, early = replace(soft, ke_tolerance=1e-2).generate(seed=4)
    assert early.stiff_time <= early.settling_time


def test_pluviation_refuses_bad_input_and_says_when_it_does_not_settle():
    from rockimpact.generate.pluviation import Pluviation, SettlingError

    with pytest.raises(ParameterError, match=r"box width 0.1 m is smaller than four of the largest"):
        Pluviation(PSD(0.03, 1.5), (0.1, 0.2, 0.2))
    with pytest.raises(ParameterError, match=r"safety must lie in \(0, 1\).*got 1.1 \[-\]"):
        Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17), safety=1.1)
    with pytest.raises(ParameterError, match=r"skin_ratio must be positive and finite, got 0 \[-\]"):
        Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17), skin_ratio=0.0)
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(ParameterError, match=r"rain_stiffness must lie in \(0, 1\].*got %g "
                                                 r"\[-\]" % bad):
            Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17), rain_stiffness=bad)
    with pytest.raises(SettlingError, match=r"did not settle in .* s"):
        Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17), max_time=0.05).generate(seed=1)


def test_cached_packing_is_identical_to_the_fresh_one(small_packing, tmp_path, monkeypatch):
    """Second request of the same stratum: loaded from the cache, identical grains, same
    report; another seed is another file."""
    from rockimpact.io.packings import cache_key, cached_packing, load_packing

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(tmp_path))
    plu, (packing, report) = small_packing

    class Known:  # the fixture's generator, without generating twice
        def parameters(self):
            return plu.parameters()

        def generate(self, seed, progress=False):
            assert seed == 4
            return packing, report

    first, rep1, cached1 = cached_packing(Known(), seed=4)
    second, rep2, cached2 = cached_packing(Known(), seed=4)
    assert (cached1, cached2) == (False, True)
    for name in ("position", "radius", "mass", "inertia", "flags", "ids"):
        assert np.array_equal(getattr(second, name), getattr(packing, name))
    assert rep2 == rep1 == report.as_dict()
    assert cache_key(plu.parameters(), 4) != cache_key(plu.parameters(), 5)
    files = list(tmp_path.glob("*.h5"))
    _, params, _, seed = load_packing(files[0])
    assert params == plu.parameters() and seed == 4


def test_an_unreadable_cache_file_is_named_set_aside_and_recomputed(small_packing, tmp_path,
                                                                     monkeypatch):
    """A packing file cut short or empty (a crash, a full disk) is named in a warning, kept
    beside as <name>.unreadable, and the packing is generated again; likewise a JSON entry."""
    from rockimpact.io.packings import (UnreadableCacheWarning, cache_folder, cache_key,
                                        cached_json, cached_packing)

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(tmp_path))
    plu, (packing, report) = small_packing

    class Known:
        def parameters(self):
            return plu.parameters()

        def generate(self, seed, progress=False):
            return packing, report

    path = cache_folder() / f"{cache_key(plu.parameters(), 4)}.h5"
    for broken in (b"", b"\x89HDF\r\n\x1a\n cut short"):
        path.write_bytes(broken)
        with pytest.warns(UnreadableCacheWarning, match=re.escape(str(path))):
            again, _, cached = cached_packing(Known(), seed=4)
        assert not cached and np.array_equal(again.position, packing.position)
        assert path.with_name(path.name + ".unreadable").read_bytes() == broken
        assert cached_packing(Known(), seed=4)[2]  # the new file is read back
    json_path = cache_folder() / f"wave-{cache_key({'a': 1}, 4)}.json"
    json_path.write_text('{"speed": 19')
    with pytest.warns(UnreadableCacheWarning, match="wave-"):
        assert cached_json("wave", {"a": 1}, 4, lambda: {"speed": 190.0}) == {"speed": 190.0}


def test_the_cache_key_holds_the_generator_version(small_packing):
    """A pluviation of another algorithm version is another stratum."""
    from rockimpact.io.packings import cache_key

    plu, _ = small_packing
    assert plu.parameters()["algorithm"] == type(plu).ALGORITHM

    class Next(type(plu)):
        ALGORITHM = type(plu).ALGORITHM + 1

    newer = Next(**{f: getattr(plu, f) for f in plu.__dataclass_fields__})
    assert cache_key(newer.parameters(), 4) != cache_key(plu.parameters(), 4)


def test_stratum_command_prints_the_report_and_uses_the_cache(small_packing, tmp_path, monkeypatch, capsys):
    import json

    from rockimpact.cli import main
    from rockimpact.io.packings import cache_folder, cache_key, save_packing

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(tmp_path))
    plu, (packing, report) = small_packing
    save_packing(cache_folder() / f"{cache_key(plu.parameters(), 4)}.h5", packing,
                 plu.parameters(), report.as_dict(), 4)
    argv = ["stratum", "--size", "0.2", "0.2", "0.17", "--d50", "0.03", "--cu", "1.5",
            "--mu0", "0.3", "--seed", "4", "--json", "--out", str(tmp_path / "s.h5")]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    keys = {"n_grains", "e", "dr", "solid_fraction", "density", "k0", "coordination", "d10",
            "d50", "d60", "seconds", "cached"}
    assert keys <= out.keys() and out["cached"] is True
    assert out["e"] == report.void_ratio and out["n_grains"] == len(packing)
    assert (tmp_path / "s.h5").exists()
    assert main(["stratum", "--size", "0.2", "0.2", "0.17", "--cu", "0.8"]) == 2
    assert "cu must lie in (1, 6)" in capsys.readouterr().err


def test_density_control_finds_the_friction_for_a_target_void_ratio():
    """e_min/e_max from a short series, Dr of a state, and a search for mu0 that lands on a
    target e between them (small box: the numbers are those of this box, not the paper's)."""
    from rockimpact.generate.density import density_bounds, find_friction, relative_density
    from rockimpact.generate.pluviation import Pluviation

    template = Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17))
    bounds = density_bounds(template, seed=1, dense=((0.0, 0.2),), loose=((0.6, 0.02),))
    assert bounds.e_max > bounds.e_min + 0.1
    target = bounds.void_ratio(0.5)
    assert relative_density(target, bounds.e_min, bounds.e_max) == pytest.approx(0.5)
    search = find_friction(replace(template, fall_height=0.2), seed=1, target_e=target,
                           tolerance=0.03, friction_max=0.6)
    assert search.report.void_ratio == pytest.approx(target, abs=0.03)
    assert 0.0 < search.friction < 0.6
    with pytest.raises(ParameterError, match=r"denser than the densest this pluviation reaches"):
        find_friction(template, seed=1, target_e=0.3, tolerance=0.01)
    with pytest.raises(ParameterError, match=r"dr must lie in \[0.0, 1.0\]"):
        bounds.void_ratio(1.2)


def test_validity_range_warnings():
    from rockimpact.generate.psd import ValidityWarning, check_validity

    assert check_validity(PSD(0.09, 1.5), 0.45) == []
    with pytest.warns(ValidityWarning, match=r"D50 = 0.1 m exceeds 0.2 R = 0.09 m"):
        check_validity(PSD(0.1, 1.5), 0.45)
    with pytest.warns(ValidityWarning, match=r"Cu = 1.1 lies outside \[1.25"):
        check_validity(PSD(0.09, 1.1), 0.45)
    with pytest.warns(ValidityWarning, match=r"Cu = 3 lies outside"):
        check_validity(PSD(0.09, 3.0), 0.45)


def _settled_columns(layers=40, d=0.1, n_side=4):
    """Columns of equal grains (a hair apart sideways) settled under gravity."""
    g = np.arange(n_side) * 1.001 * d + d / 2
    z = np.arange(layers) * d + d / 2
    x = np.stack(np.meshgrid(g, g, z, indexing="ij"), -1).reshape(-1, 3)
    p = ParticleState.spheres(x, 0.5 * d, 2690.0, rotation=False)
    planes = box_planes((0, 0, 0), (n_side * 1.001 * d + 0.001, n_side * 1.001 * d + 0.001, 10.0))
    law = LinearCoulomb(kn_over_d=8.1e6 / d, friction=0.0, restitution=0.05)  # pairs: 8.1e6 N/m
    sim = Simulation(p, law, planes=planes, max_initial_overlap=0.01)
    sim.run(until=At(seconds=0.3))
    settled = sim.particles.copy()
    settled.velocity[...] = 0.0
    return settled, planes


def test_p_wave_speed_of_grain_columns_and_stiffness_calibration():
    """Columns of grains are 1-D chains: long waves travel at d sqrt(k_n/m) (within 5 %,
    a 5 ms pulse is 12 grains long); calibrating K_n/D to twice that speed reaches it within
    1 %, near four times the stiffness."""
    from rockimpact.measure.waves import calibrate_stiffness, p_wave_speed

    d = 0.1
    p, planes = _settled_columns(d=d)
    chain = d * math.sqrt(8.1e6 / p.mass[0])
    law = LinearCoulomb(kn_over_d=8.1e6 / d, friction=0.0)  # k_n = 8.1e6 N/m between grains
    w = p_wave_speed(p.copy(), law, planes, heights=(1.0, 2.0), duration=5e-3, settle=0.0)
    assert w.speed == pytest.approx(chain, rel=5e-2)
    # each measurement first settles the columns at its own stiffness (damped, briefly)
    new_law, check, first = calibrate_stiffness(p, law, planes, 2 * w.speed, heights=(1.0, 2.0),
                                                duration=5e-3, settle=0.3, settle_restitution=0.05)
    assert first.speed == pytest.approx(w.speed, rel=1e-2)
    assert new_law.kn_over_d == pytest.approx(4 * law.kn_over_d, rel=0.1)
    assert check.speed == pytest.approx(2 * w.speed, rel=1e-2)


def test_signal_speed_bound_is_root_two_chain_speeds_under_the_linear_law():
    """d_min / t_c: t_c is set by the lightest grain on a wall (twice a pair's stiffness),
    so the bound is sqrt(2) times the chain's d sqrt(k_n/m), for any grain size."""
    from rockimpact.measure.waves import signal_speed_bound

    law = LinearCoulomb(kn_over_d=90e6, friction=0.35)
    for d in (0.06, 0.09, 0.12):
        p = ParticleState.spheres(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
                                  [0.5 * d, 0.75 * d], 2690.0)
        chain = d * math.sqrt(90e6 * d / p.mass[0])
        assert signal_speed_bound(law, p) == pytest.approx(math.sqrt(2) * chain, rel=1e-12)


def test_arrivals_ignore_what_moves_the_upper_slab_before_the_pulse_can_reach_it():
    """The record of the 4 m soft-rain stratum (s = 0.5, seed 1) that gave 815 m/s: the
    upper slab (2.8 m) swung up 2 ms after the lower slab's peak (1.0 m), sooner than the
    fastest wave could carry the pulse there (the packing's own settling: the slab between
    saw nothing), and the pulse arrived 9 ms after it (200 m/s). Neither the stop test nor
    the arrival takes the swing, where the running maxima of the whole record stopped; an
    upper slab whose velocity only falls inside the window has no arrival."""
    from rockimpact.measure.waves import arrivals, pulse_passed

    t = np.arange(0.0, 0.03, 2.5e-5)

    def bump(centre, height, width=0.8e-3):
        return height * np.exp(-0.5 * ((t - centre) / width) ** 2)

    lower = bump(6.3e-3, 0.022)
    upper = bump(8.3e-3, 0.0064, width=1.5e-3) + bump(15.3e-3, 0.013)
    earliest = 1.8 / 357.0  # 1.8 m at the paper law's bound
    passed = [pulse_passed(t[:k], lower[:k], upper[:k], earliest, 0.05)
              for k in range(1, t.size + 1)]
    assert t[passed.index(True)] == pytest.approx(15.3e-3 + 0.8e-3 * math.sqrt(2 * math.log(2)),
                                                  abs=5e-5)  # half the peak, past it
    a1, a2, peaks = arrivals(t, lower, upper, earliest)
    assert a1 == pytest.approx(6.3e-3, abs=1e-7) and a2 == pytest.approx(15.3e-3, abs=1e-6)
    assert peaks == (pytest.approx(0.022), pytest.approx(0.013, rel=1e-3))
    # the running maxima of the whole record stop at the swing's fall, before the pulse
    old_stop = next(k for k in range(1, t.size) if t[k] > 2e-3 and lower[:k].max() > 0.01
                    and upper[:k].max() > 0.2 * lower[:k].max()
                    and upper[k - 1] < 0.5 * upper[:k].max())
    assert t[old_stop] < 12e-3
    with pytest.raises(ParameterError, match="no pulse arrival"):
        arrivals(t, lower, bump(8.3e-3, 0.0064, width=4e-3), earliest)


def test_stratum_command_reaches_a_target_dr_through_the_specimen_search(small_packing, tmp_path,
                                                                        monkeypatch, capsys):
    """--dr: e_min/e_max come from the cache, the mu0 search from find_friction on the
    specimen (its physics is tested above; here it is replaced by a stand-in that returns
    the fixture's friction), and the reported Dr is that of the packing's e."""
    import json

    from rockimpact.cli import main
    from rockimpact.generate import density
    from rockimpact.generate.density import DensitySearch, specimen
    from rockimpact.io.packings import cache_folder, cache_key, save_packing

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(tmp_path))
    plu, (packing, report) = small_packing  # mu0 = 0.3
    e_min, e_max = report.void_ratio - 0.2, report.void_ratio + 0.1
    small = specimen(replace(plu, friction=0.0))
    key = cache_key({"bounds_of": replace(small, friction=0.0, fall_height=0.0).parameters()}, 4)
    (tmp_path / f"bounds-{key}.json").write_text(json.dumps({"e_min": e_min, "e_max": e_max,
                                                             "runs": []}))
    asked = {}

    def search(template, seed, target_e, tolerance):
        asked.update(target=target_e, size=template.size)
        return DensitySearch(0.3, packing, report, target_e, [(0.3, report.void_ratio)])

    monkeypatch.setattr(density, "find_friction", search)
    save_packing(cache_folder() / f"{cache_key(plu.parameters(), 4)}.h5", packing,
                 plu.parameters(), report.as_dict(), 4)
    argv = ["stratum", "--size", "0.2", "0.2", "0.17", "--d50", "0.03", "--dr", "0.6",
            "--seed", "4", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert asked["target"] == pytest.approx(e_max - 0.6 * (e_max - e_min))
    assert out["mu0"] == 0.3 and out["cached"] is True
    assert out["dr"] == pytest.approx((e_max - report.void_ratio) / (e_max - e_min))
    assert (out["e_min"], out["e_max"]) == (pytest.approx(e_min), pytest.approx(e_max))
    assert main([a if a != "0.6" else "1.4" for a in argv]) == 2
    assert "dr must lie in [0.0, 1.0]" in capsys.readouterr().err


def test_a_scenes_rain_stiffness_reaches_its_pluviation_and_its_run_key_only_when_soft():
    """The scene key ``rain_stiffness``: passed to the stratum's pluviation, in the run key
    only below 1 (a stored run's key is unchanged), refused outside (0, 1] by name."""
    from rockimpact.campaign.spec import run_key
    from rockimpact.scenes.impact import ImpactScene

    reference = ImpactScene.from_dict({"scale": "demo", "height": "4.9 m", "seed": 1})
    assert "rain_stiffness" not in reference.identity()
    assert run_key("dem-fe", reference) == "dem-fe-46a4a640e25c5288"
    soft = ImpactScene.from_dict({"scale": "demo", "rain_stiffness": 0.25})
    assert soft.pluviation().rain_stiffness == 0.25 and soft.identity()["rain_stiffness"] == 0.25
    assert reference.pluviation().parameters() == replace(soft.pluviation(),
                                                          rain_stiffness=1.0).parameters()
    for bad in (0.0, 1.5):
        with pytest.raises(ParameterError, match=r"rain_stiffness must .*got %g \[-\]" % bad):
            ImpactScene(rain_stiffness=bad)


@pytest.mark.parametrize("grains", [{}, {"young": 25e9, "poisson": 0.25}],
                         ids=["linear", "hertz-mindlin"])
def test_a_soft_rain_locks_the_friction_on_the_laws_own_stiffness(grains, monkeypatch):
    """Linear and Hertz-Mindlin grains: when the friction is raised, the contacts are the
    deposition law's own (K_n/D or E, not the rain's fraction), and the step is the one
    that law sets."""
    from rockimpact.dem.checks import time_step_limits
    from rockimpact.generate import pluviation as pl

    locked = []
    apply = pl._Lock.apply

    def watched(lock, sim):
        apply(lock, sim)
        if lock.time is not None and not locked:
            limits = time_step_limits(sim.law, sim.particles)
            locked.append((sim.law, sim.dt, min(limits.values())))

    monkeypatch.setattr(pl._Lock, "apply", watched)
    plu = pl.Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17), rain_stiffness=0.25, **grains)
    _, report = plu.generate(seed=4)
    (law, dt, critical), = locked
    assert law == plu.law().replace(friction=plu.lock_friction)
    assert dt == pytest.approx(plu.safety * critical)
    assert report.stiff_time <= report.lock_time
