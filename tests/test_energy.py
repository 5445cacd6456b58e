"""Energy invariants of the DEM step."""

import numpy as np
import pytest

from rockimpact import At, LinearCoulomb, Simulation, box_planes

from helpers import lattice_assembly


def _gas(backend, friction, gravity, rotation=True, seed=1, safety=0.1):
    # 216 grains packed closely enough to collide constantly in a closed box
    r = 0.045
    p = lattice_assembly(6, r, spacing=2.25 * r, speed=0.5, seed=seed, rotation=rotation)
    planes = box_planes((0, 0, 0), (7 * 2.25 * r,) * 3, top=True)
    law = LinearCoulomb(kn=8.1e6, friction=friction)
    return Simulation(p, law, planes=planes, gravity=gravity, safety=safety, backend=backend)


def test_frictionless_undamped_assembly_conserves_energy(backend):
    """10^4 steps of a colliding frictionless assembly: |dE| / E0 < 1e-3."""
    sim = _gas(backend, friction=0.0, gravity=(0, 0, 0))
    e0 = sim.energy()
    sim.run(until=At(step=10_000))
    e1 = sim.energy()
    assert sim.neighbours.rebuilds > 5  # the grains really moved and met
    assert abs(e1.balance - e0.balance) / e0.balance < 1e-3


def test_friction_ledger_closes_the_balance(backend):
    """With friction and rotations, kinetic + rotational + elastic + friction stays at its
    initial value over 10^4 steps (to 2e-3 of it) while friction takes half of it."""
    sim = _gas(backend, friction=0.35, gravity=(0, 0, 0))
    e0 = sim.energy()
    sim.run(until=At(step=10_000))
    e1 = sim.energy()
    assert e1.friction > 0.3 * e0.kinetic
    assert e1.rotational > 0
    assert abs(e1.error) < 2e-3 * e0.kinetic


def test_friction_ledger_error_converges_with_the_step():
    """Under gravity (the grains settle, friction takes ~280 J) the closure error is a time
    discretisation error: it falls at least 2.5x for each halving of dt."""
    errors = []
    for safety in (0.1, 0.05, 0.025):
        sim = _gas("numba", friction=0.35, gravity=(0, 0, -9.81), safety=safety)
        sim.run(until=At(seconds=1e3 * sim.dt_critical))
        errors.append(abs(sim.energy().error))
        assert sim.energy().friction > 200.0
    assert errors[0] < 3e-3 * sim.energy().friction
    assert errors[0] / errors[1] > 2.5 and errors[1] / errors[2] > 2.5


def test_numba_and_numpy_integrate_the_same_trajectory():
    """The same scene on both backends: same state after 500 steps (to round-off growth)."""
    sims = [_gas(b, friction=0.35, gravity=(0, 0, -9.81)) for b in ("numpy", "numba")]
    for s in sims:
        s.run(until=At(step=500))
    a, b = (s.particles for s in sims)
    oa, ob = np.argsort(a.ids), np.argsort(b.ids)
    assert np.allclose(a.position[oa], b.position[ob], atol=1e-9, rtol=0)
    assert np.allclose(a.velocity[oa], b.velocity[ob], atol=1e-7, rtol=0)
    assert np.allclose(a.angular_velocity[oa], b.angular_velocity[ob], atol=1e-5, rtol=0)
    assert sims[0].energy().friction == pytest.approx(sims[1].energy().friction, rel=1e-6)


def test_backends_agree_with_a_rebuild_every_step():
    """Forcing a rebuild (re-sort, history transfer) at every step for 2,000 steps changes
    nothing between the backends, and no pair that is apart keeps a spring."""
    sims = [_gas(b, friction=0.35, gravity=(0, 0, -9.81)) for b in ("numpy", "numba")]
    for _ in range(2000):
        for s in sims:
            s._rebuild()
            s.run(until=At(step=s.step + 1))
    a, b = (s.particles for s in sims)
    oa, ob = np.argsort(a.ids), np.argsort(b.ids)
    assert np.allclose(a.position[oa], b.position[ob], atol=1e-8, rtol=0)
    for s in sims:
        c, p = s.contacts, s.particles
        rows = c.pair_rows()
        apart = np.linalg.norm(p.position[c.partners] - p.position[rows], axis=1) >= \
            p.radius[rows] + p.radius[c.partners]
        assert not np.any(c.shear[apart] != 0)
    assert sims[1].energy().friction == pytest.approx(sims[0].energy().friction, rel=1e-6)


def test_grains_of_prescribed_motion_are_booked_as_work(backend):
    """A FIXED grain driven at constant speed shoves a free one along the floor: the
    driver's power closes the ledger (its own kinetic and potential energy stay out)."""
    from rockimpact import FIXED, ParticleState, Plane

    r = 0.045
    p = ParticleState.spheres([[0.1, 0.2, r - 2e-5], [0.1 + 2 * r + 1e-3, 0.2, r - 2e-5]], r,
                              2690.0, velocity=[[0.5, 0, 0.05], [0, 0, 0]], rotation=False)
    p.flags[0] |= FIXED
    sim = Simulation(p, LinearCoulomb(kn=8.1e6, friction=0.3), planes=[Plane((0, 0, 0), (0, 0, 1))],
                     safety=0.05, backend=backend)
    sim.run(until=At(seconds=0.05))
    e = sim.energy()
    assert e.wall_work > 0.01  # the driver pushed
    assert abs(e.error) < 2e-3 * e.wall_work


def test_the_ledger_closes_through_a_hertz_block_impact(backend):
    """A 5 kg block hits a grain resting on a floor, Hertz contacts without dashpots: the
    balance stays within 2e-3 of the block's kinetic energy at every step, at the peak of
    the compression too (the block's contacts store their energy with the rigid-partner
    moduli, as their force has them)."""
    from rockimpact import HertzMindlin, ParticleState, sphere_block
    from rockimpact.measure import EnergyRecorder
    from rockimpact.triggers import Every

    grain = ParticleState.spheres([[0.5, 0.5, 0.05]], 0.05, 2690.0)
    block = sphere_block(0.15, 5.0, (0.5, 0.5, 0.25 + 1e-4), velocity=(0.0, 0.0, -2.0))
    law = HertzMindlin(young=5e7, poisson=0.25, friction=0.3)
    energy = EnergyRecorder(Every())
    sim = Simulation(grain, law, planes=box_planes((0, 0, 0), (1, 1, 1)), block=block,
                     safety=0.05, backend=backend, recorders=[energy])
    sim.run(until=At(seconds=0.01))
    e_in = 0.5 * 5.0 * 4.0
    assert energy.table["elastic"].max() > 0.3 * e_in  # the contacts stored much of it
    assert np.abs(energy.table["error"]).max() < 2e-3 * e_in
