"""Kernel by kernel: the Numba body equals its NumPy reference on random inputs."""

import numpy as np
import pytest

from rockimpact import LinearCoulomb, HertzMindlin
from rockimpact.dem import kernels, reference
from rockimpact.dem.neighbours import CellGrid, planes_within_reach


def test_closest_point_on_triangle():
    rng = np.random.default_rng(0)
    for _ in range(300):
        a, b, c, p = rng.normal(size=(4, 3))
        ref = reference.closest_on_triangle(p[None], a[None], b[None], c[None])[0]
        got = np.array(kernels.closest_on_triangle(*p, *a, *b, *c))
        assert np.allclose(got, ref, atol=1e-9)
        # the closest point beats every sampled point of the triangle
        q = got @ np.stack([a, b, c])
        s = rng.dirichlet([1, 1, 1], size=200) @ np.stack([a, b, c])
        assert np.linalg.norm(p - q) <= np.linalg.norm(p - s, axis=1).min() + 1e-12


def test_facet_candidates_agree():
    rng = np.random.default_rng(1)
    pos = rng.random((400, 3))
    radius = 0.02 + 0.02 * rng.random(400)
    vertices = rng.random((30, 3))
    triangles = rng.integers(0, 30, size=(20, 3))
    triangles = triangles[np.all(np.diff(np.sort(triangles, axis=1), axis=1) > 0, axis=1)]
    grid = CellGrid(pos, 2 * radius.max() + 0.01)
    order, cell_start = kernels.cell_sort(pos, grid.lo, grid.inv_cell, grid.dims)
    pos, radius = pos[order], radius[order]
    a = kernels.facet_candidates(pos, radius, cell_start, grid.lo, grid.inv_cell, grid.dims,
                                 vertices, triangles, 0.01)
    b = reference.facet_candidates(pos, radius, cell_start, grid.lo, grid.inv_cell, grid.dims,
                                   vertices, triangles, 0.01)
    assert a[0].size > 20
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])

#: a long step, so that some random pairs are within |v_n| dt/2 of touching
DT = 2e-4


@pytest.mark.parametrize("law", [LinearCoulomb(kn_over_d=90e6, friction=0.3, restitution=0.6),
                                 LinearCoulomb(kn_over_d=90e6, friction=0.3),
                                 LinearCoulomb(kn_over_d=90e6, friction=0.0, restitution=0.6),
                                 HertzMindlin(young=1e8, poisson=0.3, friction=0.3, restitution=0.7)])
@pytest.mark.parametrize("rotate", [True, False])
def test_pair_and_gather_kernels_agree(law, rotate):
    """Dense random overlaps with spin and old springs (slip and stick), and pairs about to
    touch; a plane with old springs on grains touching it and apart from it: same forces,
    torques, springs (the planes' too) and energies. Without rotation the compiled kernels
    take the pair buffer's 3 force columns alone, the reference all 6. The compiled gather
    looks at the plane for the grains a rebuild would mark alone (within r + skin, or
    sprung), the reference at every grain; a frictionless law releases the old springs and
    skips the slider where there are none."""
    rng = np.random.default_rng(2)
    n = 300
    pos = rng.random((n, 3)) * 0.5
    radius = 0.03 + 0.01 * rng.random(n)
    vel, omega = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 5
    vel_p = vel + 0.1 * rng.normal(size=(n, 3))  # the end-of-step prediction the dashpots read
    mass = 2690 * 4 / 3 * np.pi * radius**3
    offsets, partners = reference.build_pairs(pos, radius, None, None, None, None, 0.005)
    # half the pairs carry a spring (as after a rebuild), the rest none
    shear0 = rng.normal(size=(partners.size, 3)) * 1e-4 * (rng.random((partners.size, 1)) < 0.5)
    P = law.kernel_parameters("grain")
    plane_shear0 = rng.normal(size=(n, 1, 3)) * 1e-4 * (rng.random((n, 1, 1)) < 0.5)
    assert np.any((pos[:, 2] < radius) & (plane_shear0[:, 0, 0] != 0))  # touching, sprung
    assert np.any((pos[:, 2] > radius) & (plane_shear0[:, 0, 0] != 0))  # apart, sprung
    out = []
    for k, f in ((kernels, kernels.for_law(law)), (reference, reference.for_law(law))):
        shear = shear0.copy()
        pf = np.zeros((partners.size, 6 if rotate or k is reference else 3))
        active = np.any(shear0 != 0, axis=1).astype(np.uint8)  # the kernels' precondition
        force, torque = np.zeros((n, 3)), np.zeros((n, 3))
        e = f.pair_forces(pos, vel, omega, radius, mass, offsets, partners, shear, pf, active,
                          force, torque, P, DT, rotate, True, True, vel_p, law.has_dashpots(),
                          law.damps_near_touch())
        t_offsets, t_pairs = k.transpose_pairs(offsets, partners)
        v, w, plane_shear = vel.copy(), omega.copy(), plane_shear0.copy()
        pn, normal = np.array([[0.0, 0, 0]]), np.array([[0.0, 0, 1]])
        marks = planes_within_reach(pos, radius, pn, normal, 0.01, plane_shear0)
        assert 0 < marks.sum() < n
        e2 = f.gather_kick(v, w, pos, radius, mass, 1 / mass, 1 / (0.4 * mass * radius**2),
                           np.zeros(n, np.uint8), force, torque, t_offsets, t_pairs, pf, pn,
                           normal, plane_shear, marks,
                           law.kernel_parameters("rigid"), np.zeros((1, 3)), np.zeros((1, 3)),
                           False, np.array([0, 0, -9.81]), DT, rotate, vel_p,
                           law.has_dashpots(), law.damps_near_touch())
        pf = np.hstack([pf, np.zeros((pf.shape[0], 6 - pf.shape[1]))])  # the torques: none
        out.append((shear, pf, force, torque, v, w, e, e2, active, plane_shear))
    # a linear dashpot also acts on pairs within |v_n| dt/2 of touching (active = 2)
    assert (2 in out[0][8]) == law.damps_near_touch()
    assert np.array_equal(out[0][8], out[1][8])
    for x, y in zip(out[0][:6] + out[0][9:], out[1][:6] + out[1][9:]):
        assert np.allclose(x, y, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(y).max()))
    assert np.allclose(out[0][6], out[1][6], rtol=1e-9)
    assert np.allclose(out[0][7], out[1][7], rtol=1e-9)
    assert out[0][6][0] != 0.0  # some contacts slipped (the random springs are over the cap)
    assert not out[0][9][pos[:, 2] > radius].any()  # a plane's spring is reset once apart


def _random_grains(rng, n):
    pos = rng.random((n, 3)) * 0.4
    radius = 0.03 + 0.01 * rng.random(n)
    return pos, radius, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 5, 2690 * 4 / 3 * np.pi * radius**3


@pytest.mark.parametrize("law", [LinearCoulomb(kn_over_d=90e6, friction=0.3, restitution=0.6),
                                 HertzMindlin(young=1e8, poisson=0.3, friction=0.3)])
def test_block_kernel_agrees(law):
    rng = np.random.default_rng(4)
    pos, radius, vel, omega, mass = _random_grains(rng, 200)
    bpos = np.array([0.2, 0.2, 0.2])
    grains = np.flatnonzero(np.linalg.norm(pos - bpos, axis=1) < 0.15 + radius + 0.02)
    shear0 = rng.normal(size=(grains.size, 3)) * 1e-4
    out = []
    for k in (kernels.for_law(law), reference.for_law(law)):
        shear, ef, et, res = shear0.copy(), np.zeros((200, 3)), np.zeros((200, 3)), np.zeros(6)
        e = k.block_forces(pos, vel, omega, radius, mass, grains, shear, bpos,
                           np.array([0.3, 0.0, -2.0]), np.array([0.0, 4.0, 0.0]), 0.15, 50.0,
                           law.kernel_parameters("rigid"), DT, ef, et, True, res,
                           vel + 0.1, np.array([0.3, 0.1, -2.1]), law.has_dashpots(),
                           law.damps_near_touch())
        out.append((shear, ef, et, res, np.array(e)))
    assert np.abs(out[0][3]).max() > 0
    for x, y in zip(*out):
        assert np.allclose(x, y, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(y).max()))


def test_facet_kernel_agrees():
    rng = np.random.default_rng(5)
    pos, radius, vel, omega, mass = _random_grains(rng, 150)
    pos[:, 2] = rng.random(150) * 0.05  # near the floor z = 0, some touching two facets
    from rockimpact import FacetWall

    wall = FacetWall.rectangle((0, 0, 0), (0.4, 0, 0), (0, 0.4, 0), 3, 3)
    wall.vertex_velocity[:, 2] = rng.normal(size=wall.vertices.shape[0]) * 0.1
    grain, facet = reference.facet_candidates(pos, radius, None, None, None, None,
                                              wall.vertices, wall.triangles, 0.01)
    shear0 = rng.normal(size=(grain.size, 3)) * 1e-4 * (rng.random((grain.size, 1)) < 0.5)
    out = []
    law = LinearCoulomb(kn=8.1e6, friction=0.3, restitution=0.8)
    for k in (kernels.for_law(law), reference.for_law(law)):
        shear, ef, et, vf = shear0.copy(), np.zeros((150, 3)), np.zeros((150, 3)), np.zeros_like(wall.vertices)
        e = k.facet_forces(pos, vel, omega, radius, mass, grain, facet, shear, wall.vertices,
                           wall.vertex_velocity, wall.triangles, law.kernel_parameters("rigid"),
                           1e-5, ef, et, vf, True, vel + 0.1, law.has_dashpots())
        stored = k.facet_elastic_energy(pos, radius, grain, facet, shear, wall.vertices,
                                        wall.triangles, law.kernel_parameters("rigid"))
        out.append((shear, ef, et, vf, np.array(e), np.array(stored)))
    assert np.abs(out[0][1]).max() > 0 and out[0][5] > 0
    for x, y in zip(*out):
        assert np.allclose(x, y, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(y).max()))


def test_fixed_grain_power_agrees():
    """Power of grains of prescribed motion: the contact force (total minus weight) against
    their velocity, the same in both backends and equal to a hand sum."""
    rng = np.random.default_rng(3)
    n = 50
    force, torque, vel, omega = (rng.normal(size=(n, 3)) for _ in range(4))
    mass = rng.uniform(0.5, 2.0, n)
    fixed = np.array([1, 7, 30], dtype=np.int64)
    gravity = np.array([0.0, 0.0, -9.81])
    expected = -sum(np.dot(force[i] - mass[i] * gravity, vel[i]) + np.dot(torque[i], omega[i])
                    for i in fixed)
    for backend in (kernels, reference):
        got = backend.fixed_power(fixed, force, torque, mass, vel, omega, gravity)
        assert got == pytest.approx(expected, rel=1e-12)


def test_predicted_velocities_agree_and_keep_the_drivers_velocity():
    """The end-of-step velocity the dashpots read, v + dt/2 F/m: the same in both backends
    and equal to a hand sum; grains of prescribed motion keep their velocity."""
    from rockimpact.flags import FIXED

    rng = np.random.default_rng(6)
    n, dt = 60, 1e-4
    vel, force = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 100
    inv_mass = 1 / rng.uniform(0.5, 2.0, n)
    flags = np.zeros(n, dtype=np.uint8)
    flags[[5, 22]] = FIXED
    expected = np.where((flags == FIXED)[:, None], vel, vel + 0.5 * dt * force * inv_mass[:, None])
    for backend in (kernels, reference):
        out = np.full((n, 3), np.nan)
        backend.predict_velocity(vel, force, inv_mass, flags, dt, out)
        assert np.allclose(out, expected, rtol=1e-14, atol=0)


def test_grain_energies_agree_and_leave_the_drivers_out():
    """Kinetic, rotational and potential energy of the free grains, the same in both
    backends and equal to a hand sum; grains of prescribed motion count nothing."""
    from rockimpact.flags import FIXED

    rng = np.random.default_rng(4)
    n = 80
    vel, omega, pos = (rng.normal(size=(n, 3)) for _ in range(3))
    mass, inertia = rng.uniform(0.5, 2.0, n), rng.uniform(0.01, 0.1, n)
    flags = np.zeros(n, dtype=np.uint8)
    flags[[3, 40]] = FIXED
    gravity = np.array([0.0, 0.0, -9.81])
    free = flags == 0
    expected = (0.5 * np.sum(mass[free] * np.sum(vel[free] ** 2, axis=1)),
                0.5 * np.sum(inertia[free] * np.sum(omega[free] ** 2, axis=1)),
                -np.sum(mass[free] * (pos[free] @ gravity)))
    for backend in (kernels, reference):
        got = backend.grain_energies(mass, inertia, vel, omega, pos, flags, gravity)
        assert got == pytest.approx(expected, rel=1e-12)


def _sticky_law(pull):
    """A class named ``Sticky`` (the same module and name at every call) whose stored energy
    is the linear law's plus ``pull`` [N] times the overlap."""
    import numba
    from dataclasses import dataclass

    from rockimpact.dem.laws.linear import linear_energy
    from rockimpact.jit import DEM_OPTIONS

    @numba.njit(inline="always", **DEM_OPTIONS)
    def sticky_energy(delta, sx, sy, sz, r_eff, P):
        return linear_energy(delta, sx, sy, sz, r_eff, P) + pull * max(delta, 0.0)

    @dataclass(frozen=True)
    class Sticky(LinearCoulomb):  # the linear law's force and twins: unused here
        energy = staticmethod(sticky_energy)

    return Sticky


def test_two_laws_of_the_same_name_never_share_compiled_kernels():
    """The force kernels are compiled per law class and cached on disk under a digest of the
    law's code: two classes of one name and module, whose energies differ, get their own.
    (The facet energy kernel, serial and small, compiles in seconds where the parallel
    force kernels take tens.)"""
    from rockimpact import FacetWall

    wall = FacetWall.rectangle((0, 0, 0), (0.4, 0, 0), (0, 0.4, 0), 1, 1)
    pos, radius = np.array([[0.1, 0.1, 0.029]]), np.full(1, 0.03)  # 1 mm into the floor
    grain, facet = np.zeros(1, np.int64), np.zeros(1, np.int64)
    energies = []
    for pull in (0.0, 250.0):
        law = _sticky_law(pull)(kn=1e6, friction=0.3)
        energies.append(kernels.for_law(law).facet_elastic_energy(
            pos, radius, grain, facet, np.zeros((1, 3)), wall.vertices, wall.triangles,
            law.kernel_parameters("rigid")))
    assert energies[0] == pytest.approx(0.5 * 1e6 * 0.001 ** 2)
    assert energies[1] - energies[0] == pytest.approx(250.0 * 0.001)
