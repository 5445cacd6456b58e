"""The critical step of each component (grains, block, far field), the simulation refusing
a step above the coupled one whenever a component changes, and the guard that stops a run
past its stable step."""

import math
import tomllib

import pytest

from rockimpact import (At, EnergyGrowthError, Every, LinearCoulomb, ParticleState, Plane,
                        Simulation, TimeStepError, UnstableRunError)
from rockimpact.dem.block import sphere_block
from rockimpact.dem.checks import DISC_PACKING, time_step_limits
from rockimpact.measure.guard import EnergyGuard

from helpers import SMALL_SCENE

KAPPA = 90e6  # K_n/D [Pa]: k_n = 4 KAPPA R*
LAW = LinearCoulomb(kn_over_d=KAPPA)
R_SMALL, R_BIG, DENSITY = 0.03, 0.045, 2650.0


def _grains():
    return ParticleState.spheres([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]], [R_BIG, R_SMALL], DENSITY)


def _grain_critical(grains):
    """The small grain's against a rigid wall [s]."""
    return math.sqrt(grains.mass[-1] / (4.0 * KAPPA * R_SMALL))


def test_the_block_rows_are_the_pair_and_the_block_on_a_packed_hemisphere():
    grains = _grains()
    radius, mass = 0.05, 0.2  # a block lighter than the small grain
    limits = time_step_limits(LAW, grains, sphere_block(radius, mass, (0, 0, 1)))
    m, r = grains.mass[1], R_SMALL
    m_eff, r_eff = m * mass / (m + mass), r * radius / (r + radius)
    assert limits["lightest grain"] == pytest.approx(_grain_critical(grains), rel=1e-12)
    assert limits["block and lightest grain"] == pytest.approx(
        math.sqrt(m_eff / (4.0 * KAPPA * r_eff)), rel=1e-12)
    shadows = 2.0 * DISC_PACKING * ((radius + r) / r) ** 2  # hexagonal discs on 2 pi sr
    assert limits["block on its grains"] == pytest.approx(
        math.sqrt(mass / (shadows * 4.0 * KAPPA * r_eff)), rel=1e-12)
    assert min(limits, key=limits.get) == "block on its grains"


def test_the_paper_block_does_not_lower_the_grains_step():
    grains = _grains()
    limits = time_step_limits(LAW, grains, sphere_block(0.45, 850.0, (0, 0, 1)))
    assert min(limits, key=limits.get) == "lightest grain"


def test_a_light_block_is_refused_naming_it_and_nothing_changes():
    grains = _grains()
    sim = Simulation(grains, LAW, dt=0.9 * _grain_critical(grains), gravity=(0, 0, 0))
    with pytest.raises(TimeStepError, match=r"the block \(R = 0\.05 m, 0\.2 kg\) lowers the "
                                            r"critical time step to .* s \(block on its grains\)"):
        sim.add_block(sphere_block(0.05, 0.2, (0.0, 0.0, 1.0)))
    assert sim.block is None and sim.dt_critical == pytest.approx(_grain_critical(grains))
    sim.add_block(sphere_block(0.45, 850.0, (0.0, 0.0, 1.0)))
    assert sim.report()["dt_critical_component"] == "lightest grain"
    assert set(sim.report()["time_step_limits"]) == {
        "lightest grain", "block and lightest grain", "block on its grains"}


def test_a_stiffer_law_and_a_larger_step_are_refused():
    grains = _grains()
    crit = _grain_critical(grains)
    sim = Simulation(grains, LAW, dt=0.9 * crit)
    with pytest.raises(TimeStepError, match=r"the law LinearCoulomb\(kn/D=1\.8e\+08 Pa.* "
                                            r"\(lightest grain\), below the step"):
        sim.law = LinearCoulomb(kn_over_d=2.0 * KAPPA)
    assert sim.law is LAW
    sim.law = LinearCoulomb(kn_over_d=0.5 * KAPPA)  # softer: the critical step grows
    assert sim.dt_critical == pytest.approx(math.sqrt(2.0) * crit)
    with pytest.raises(TimeStepError, match=r"dt = .* s, which exceeds the critical"):
        sim.dt = 1.5 * crit
    assert sim.dt == pytest.approx(0.9 * crit)
    sim.allow_supercritical = True
    sim.dt = 1.5 * crit
    assert sim.dt == 1.5 * crit


def _grain_between_planes(ratio):
    """A grain pressed 1 % of its radius into two parallel planes, nudged off centre by
    1e-9 of that, at ``ratio`` x the critical step: always in contact, omega dt = ratio
    sqrt(2) while both springs act."""
    grains = ParticleState.spheres([[0.0, 0.0, 0.99 * R_SMALL + 1e-11]], R_SMALL, DENSITY)
    planes = [Plane((0, 0, 0), (0, 0, 1)), Plane((0, 0, 1.98 * R_SMALL), (0, 0, -1))]
    sim = Simulation(grains, LAW, planes=planes, gravity=(0, 0, 0),
                     dt=ratio * _grain_critical(grains), allow_supercritical=True,
                     max_initial_overlap=0.02)
    stored = sim.energy().elastic  # the energy it is given [J]
    sim.recorders.append(EnergyGuard(sim.snapshot(), stored, 0.05, Every()))
    return sim


def test_the_energy_guard_stops_a_contact_past_its_stable_step_naming_the_step():
    # past the stable step (omega dt = 2.26) the nudge grows 2.7-fold a step: the guard
    # trips when its energy reaches 5 % of the stored one, after some 20 steps
    sim = _grain_between_planes(1.6)
    with pytest.raises(EnergyGrowthError, match=r"step \d+ \(t = .* s\): the coupled energy "
                                                r"ledger gained .* J = .* x the .* J given "
                                                r"\(limit 0\.05\); the .* grew most, by"):
        sim.run(until=At(step=400))
    assert 10 < sim.step < 40
    # below it (omega dt = 1.27, where Verlet's energy swings by 40 % of the nudge's) the
    # nudge stays a nudge
    stable = _grain_between_planes(0.9).run(until=At(step=400))
    assert abs(stable.particles.position[0, 2] - 0.99 * R_SMALL) < 1e-10


def test_a_simulation_pickled_before_dt_was_checked_reads_back():
    sim = Simulation(_grains(), LAW)
    old = dict(sim.__dict__)  # as an older version pickled it
    old["dt"] = old.pop("_dt")
    old["_critical_reason"] = old.pop("dt_critical_component")
    del old["allow_supercritical"], old["time_step_limits"]
    back = Simulation.__new__(Simulation)
    back.__setstate__(old)
    assert back.dt == sim.dt and back.dt_critical_component == "lightest grain"
    with pytest.raises(TimeStepError):
        back.dt = 2.0 * sim.dt_critical


def test_an_impact_past_its_stable_step_stops_and_names_it(stratum_cache, monkeypatch):
    from rockimpact.scenes import impact as im

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    scene = im.ImpactScene.from_dict(tomllib.loads(SMALL_SCENE))
    prepared = im.prepare(scene)
    sim = prepared.sim
    sim.allow_supercritical = True
    sim.dt = 3.0 * sim.dt_critical
    with pytest.raises(UnstableRunError, match=r"step \d+"):
        im.run(scene, prepared=prepared)


def test_the_impact_step_counts_its_block_before_stage_iii(stratum_cache, monkeypatch):
    """A block light enough to set the step: stage iii already runs at the step its launch
    needs, so the launch is not refused after the work."""
    from rockimpact.scenes import impact as im

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    scene = im.ImpactScene.from_dict({**tomllib.loads(SMALL_SCENE), "block_mass": 2.0})
    sim = im.prepare(scene).sim
    assert sim.block is not None and sim.dt_critical_component == "block on its grains"
    assert sim.dt == pytest.approx(scene.safety * sim.dt_critical, rel=1e-12)
