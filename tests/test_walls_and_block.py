"""Planes, facet walls and the block: contact geometry, power transfer, conservation."""

import numpy as np
import pytest

from rockimpact import (At, FacetWall, LinearCoulomb, ParticleState, Plane, Simulation,
                        sphere_block)

R = 0.045
RHO = 2690.0


def _drop(backend, x, y, wall):
    p = ParticleState.spheres([[x, y, R + 0.01]], R, RHO, velocity=[[0.3, 0.1, -1.0]])
    kw = dict(planes=[Plane((0, 0, 0), (0, 0, 1))]) if wall == "plane" else dict(
        facet_walls=[FacetWall.rectangle((0, 0, 0), (1, 0, 0), (0, 1, 0), 4, 4)])
    sim = Simulation(p, LinearCoulomb(kn=8.1e6, friction=0.3), safety=0.05, backend=backend, **kw)
    sim.run(until=At(seconds=0.03))
    return sim


@pytest.mark.parametrize("where", [(0.37, 0.41), (0.375, 0.375), (0.5, 0.5), (0.25, 0.5)])
def test_facet_wall_acts_like_the_plane(backend, where):
    """A grain bouncing and sliding on a triangulated square (inside a triangle, on a
    diagonal, on a vertex shared by six triangles, on an edge) moves as on the plane:
    a shared edge or vertex is one contact, not several."""
    a, b = _drop(backend, *where, "plane"), _drop(backend, *where, "facets")
    assert np.allclose(a.particles.position, b.particles.position, rtol=0, atol=1e-9)
    assert np.allclose(a.particles.angular_velocity, b.particles.angular_velocity, rtol=0, atol=1e-6)
    assert a.energy().friction > 0


def test_moving_facets_deliver_the_power_the_grains_receive(backend):
    """A deforming facet wall (vertices with different velocities) lifts grains: at every
    step the vertices' power sum(-F_k . v_k) equals the wall's work rate on the grains, and
    the ledger closes with the wall's work."""
    wall = FacetWall.rectangle((0, 0, 0), (1, 0, 0), (0, 1, 0), 2, 2)
    wall.vertex_velocity[:, 2] = 0.2 + 0.3 * wall.vertices[:, 0]  # a tilting lift
    xy = [(0.3, 0.3), (0.6, 0.4), (0.45, 0.7), (0.5, 0.5)]
    p = ParticleState.spheres([[x, y, R - 1e-4] for x, y in xy], R, RHO)
    sim = Simulation(p, LinearCoulomb(kn=8.1e6, friction=0.3), facet_walls=[wall], safety=0.05,
                     backend=backend)
    e0 = sim.energy().balance
    for _ in range(400):
        sim.run(until=At(step=sim.step + 1))
        power = -np.sum(wall.vertex_force * wall.vertex_velocity)
        assert power == pytest.approx(wall.power, rel=1e-9, abs=1e-12)
    assert wall.work > 0.1
    e = sim.energy()
    assert abs(e.balance - e0) < 2e-3 * wall.work


def test_block_hits_free_grain_conserving_momentum_and_energy(backend):
    """An oblique block-grain collision: momentum and (undamped, frictional) energy kept."""
    p = ParticleState.spheres([[0.0, 0, 0]], R, RHO, rotation=True)
    block = sphere_block(0.45, 850.0, position=(0.1, 0.0, R + 0.45 + 1e-4),
                         velocity=(0.5, 0.0, -3.0))
    sim = Simulation(p, LinearCoulomb(kn_over_d=90e6, friction=0.35), block=block,
                     gravity=(0, 0, 0), safety=0.05, backend=backend)
    mom0 = block.mass * block.velocity + p.mass[0] * p.velocity[0]
    e0 = sim.energy().balance
    sim.run(until=At(seconds=0.01))
    mom = sim.block.mass * sim.block.velocity + sim.particles.mass[0] * sim.particles.velocity[0]
    assert np.allclose(mom, mom0, rtol=0, atol=1e-9 * np.abs(mom0).max())
    assert np.linalg.norm(sim.particles.velocity[0]) > 3.0  # the grain was hit
    e = sim.energy()
    assert abs(e.balance - e0) < 1e-3 * e0


def test_block_on_a_bed_same_on_both_backends():
    """A block ploughing into 216 grains for 8 ms: the two backends agree on its motion."""
    from helpers import lattice_assembly

    out = []
    for backend in ("numpy", "numba"):
        p = lattice_assembly(6, R, spacing=2.25 * R, speed=0.0, seed=3, rotation=False)
        block = sphere_block(0.2, 60.0, position=(0.35, 0.35, 0.87), velocity=(0.5, 0, -4.0))
        sim = Simulation(p, LinearCoulomb(kn_over_d=90e6, friction=0.35), block=block,
                         planes=[Plane((0, 0, 0), (0, 0, 1))], safety=0.1, backend=backend)
        sim.run(until=At(seconds=0.008))
        out.append((sim.block.position.copy(), sim.block.velocity.copy(), sim.energy()))
    assert np.allclose(out[0][0], out[1][0], rtol=0, atol=1e-9)
    assert np.allclose(out[0][1], out[1][1], rtol=0, atol=1e-7)
    assert out[0][1][2] > -3.9  # the grains slowed it (free fall: -4.08 m/s)
    assert out[0][2].friction > 0.1
    assert out[0][2].friction == pytest.approx(out[1][2].friction, rel=1e-6)


def test_assigning_gravity_and_planes_takes_effect():
    """A grain at rest on a floor: with the floor removed it falls freely, at the gravity
    assigned then (v = g t, from the step after the change: its first half-kick still has
    the last step's force)."""
    grain = ParticleState.spheres([[0.0, 0.0, 0.05]], 0.05, 2690.0)
    sim = Simulation(grain, LinearCoulomb(kn=1e6), planes=[Plane((0, 0, 0), (0, 0, 1))],
                     gravity=(0.0, 0.0, -9.81), dt=1e-4)
    sim.run(until=At(step=200))
    assert abs(sim.particles.velocity[0, 2]) < 0.05  # held by the floor
    sim.planes = []
    sim.gravity = (0.0, 0.0, -2.0)
    sim.run(until=At(step=sim.step + 1))
    v0, t0 = sim.particles.velocity[0, 2], sim.time
    sim.run(until=At(step=sim.step + 100))
    assert sim.particles.velocity[0, 2] - v0 == pytest.approx(-2.0 * (sim.time - t0), rel=1e-9)
