"""Neighbour search: cell list + Verlet list against brute force, histories across rebuilds."""

import numpy as np
import pytest

from rockimpact import At, LinearCoulomb, ParticleState, Simulation, box_planes
from rockimpact.dem import kernels, reference
from rockimpact.dem.neighbours import CellGrid, carry_history

KERNELS = {"numpy": reference, "numba": kernels}


def brute_force_pairs(pos, radius, skin):
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    cut = radius[:, None] + radius[None, :] + skin
    i, j = np.nonzero(np.triu(d < cut, k=1))
    return set(zip(i.tolist(), j.tolist()))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_verlet_list_equals_brute_force(backend, seed):
    """Random polydisperse grains (Cu ~ 2, some far outliers): identical pair sets."""
    rng = np.random.default_rng(seed)
    n = 700
    pos = rng.random((n, 3)) * [1.0, 0.6, 0.8]
    pos[:5] += rng.normal(size=(5, 3)) * 3.0  # a few grains far away stretch the grid
    radius = 0.02 + 0.025 * rng.random(n)
    skin = 0.01
    k = KERNELS[backend]
    grid = CellGrid(pos, 2 * radius.max() + skin)
    order, cell_start = k.cell_sort(pos, grid.lo, grid.inv_cell, grid.dims)
    sp, sr = pos[order], radius[order]
    offsets, partners = k.build_pairs(sp, sr, cell_start, grid.lo, grid.inv_cell, grid.dims, skin)
    rows = np.repeat(np.arange(n), np.diff(offsets))
    found = {(min(a, b), max(a, b)) for a, b in zip(order[rows].tolist(), order[partners].tolist())}
    assert found == brute_force_pairs(pos, radius, skin)
    assert np.all(partners > rows)  # a half list
    assert np.all((np.diff(partners) > 0) | (np.diff(rows) != 0))  # each row ascending
    t_offsets, t_pairs = k.transpose_pairs(offsets, partners)
    assert np.all(partners[t_pairs] == np.repeat(np.arange(n), np.diff(t_offsets)))
    # with a row capacity (one pass, or two when a row outgrows it): the same list
    longest = int(np.diff(offsets).max())
    for capacity in (longest, longest // 2, 4 * longest):
        again = k.build_pairs(sp, sr, cell_start, grid.lo, grid.inv_cell, grid.dims, skin,
                              capacity)
        assert np.array_equal(again[0], offsets) and np.array_equal(again[1], partners)


def test_cell_sort_is_the_same_permutation_on_both_backends():
    rng = np.random.default_rng(5)
    pos = rng.random((500, 3))
    grid = CellGrid(pos, 0.1)
    a = reference.cell_sort(pos, grid.lo, grid.inv_cell, grid.dims)
    b = kernels.cell_sort(pos, grid.lo, grid.inv_cell, grid.dims)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_carry_history_matches_keys():
    old_keys = np.array([5, 9, 2, 7])
    old = np.array([[1.0, 0, 0], [2, 0, 0], [0, 0, 0], [4, 0, 0]])
    out = carry_history(old_keys, old, np.array([7, 3, 5, 2]))
    assert out[:, 0].tolist() == [4.0, 0.0, 1.0, 0.0]


def test_pair_histories_are_carried_pair_by_pair_on_both_backends():
    """Springs on a random half list move with their pairs through a re-sort and a new
    list (the grains moved): a pair that persists keeps its spring, a new pair starts at
    zero, on both backends, as the carry by grain ids does."""
    from rockimpact.dem.neighbours import _by_lower_id, _pair_keys

    rng = np.random.default_rng(7)
    n, skin = 600, 0.01
    radius = 0.02 + 0.02 * rng.random(n)
    ids = np.arange(n)

    def half_list(pos, rad):
        grid = CellGrid(pos, 2 * rad.max() + skin)
        order, start = kernels.cell_sort(pos, grid.lo, grid.inv_cell, grid.dims)
        p, r = pos[order], rad[order]
        return order, kernels.build_pairs(p, r, start, grid.lo, grid.inv_cell, grid.dims, skin)

    pos = rng.random((n, 3)) * 0.8
    order0, (off0, par0) = half_list(pos, radius)
    ids0, shear0 = ids[order0], rng.normal(size=(par0.size, 3))
    moved = pos[order0] + rng.normal(size=(n, 3)) * 0.005  # rows in the old order
    order, (off1, par1) = half_list(moved, radius[order0])
    ids1 = ids0[order]

    def rows(off):
        return np.repeat(np.arange(n), np.diff(off))

    def keys(i, off, par):
        return _pair_keys(i, rows(off), par, np.int64(n))

    # a spring is its row grain's displacement relative to the partner's: carried by ids
    # as the lower id's, and turned back to the new rows'
    lower = _by_lower_id(ids0, rows(off0), par0, shear0)
    by_ids = _by_lower_id(ids1, rows(off1), par1,
                          carry_history(keys(ids0, off0, par0), lower, keys(ids1, off1, par1)))
    for k in (kernels, reference):
        carried, live = k.carry_pair_history(off0, par0, shear0, order, off1, par1)
        assert np.array_equal(carried, by_ids)
        assert np.array_equal(live, np.any(by_ids != 0, axis=1))
    kept = np.count_nonzero(by_ids[:, 0])
    assert 0.5 * par1.size < kept < par1.size  # most pairs persisted, some are new
    # some pairs swapped their row and partner grains, and their springs changed sign
    row_id0 = dict(zip(keys(ids0, off0, par0).tolist(), ids0[rows(off0)].tolist()))
    new_keys = keys(ids1, off1, par1)
    swapped = np.array([row_id0.get(key, r) != r
                        for key, r in zip(new_keys.tolist(), ids1[rows(off1)].tolist())])
    assert swapped.sum() > 10


def test_a_spring_changes_sign_where_a_re_sort_swaps_its_grains(backend):
    """One pair, its spring (row grain relative to partner) s; the re-sort puts the old
    partner first: the new row grain's spring is -s."""
    k = KERNELS[backend]
    offsets, partners = np.array([0, 1, 1]), np.array([1])
    spring = np.array([[1e-4, -2e-5, 3e-6]])
    carried, live = k.carry_pair_history(offsets, partners, spring, np.array([1, 0]), offsets,
                                         partners)
    assert np.array_equal(carried, -spring) and live.tolist() == [1]
    kept, _ = k.carry_pair_history(offsets, partners, spring, np.array([0, 1]), offsets,
                                   partners)
    assert np.array_equal(kept, spring)


def test_contact_forces_do_not_depend_on_the_grains_order(backend):
    """A frictional packing with sheared contacts, re-sorted upside down (the cells are
    z-major, so the lower grain of a resting contact, its row grain, becomes the partner):
    every grain's force is the same, to round-off, as without the re-sort, step after step,
    and the grains move the same. A spring carried without its sign would give every
    swapped pair the opposite tangential force."""
    rng = np.random.default_rng(3)
    r, side = 0.02, 0.3
    # a loose lattice, 6 x 6 x 11, jittered, poured into a box
    lattice = np.stack(np.meshgrid(*[np.arange(6)] * 2, np.arange(11), indexing="ij"), -1)
    pos = (lattice.reshape(-1, 3) + 0.5) * 2.4 * r + rng.random((396, 3)) * 0.2 * r
    radius = r * (0.8 + 0.2 * rng.random(396))

    def poured():
        sim = Simulation(ParticleState.spheres(pos, radius, 2650.0),
                         LinearCoulomb(kn=2e5, friction=0.5),
                         planes=box_planes((0, 0, 0), (side, side, 1.0)), safety=0.2,
                         backend=backend)
        sim.run(until=At(seconds=0.3))
        return sim

    a, b, c = poured(), poured(), poured()
    ids = a.particles.ids.copy()
    rows = a.contacts.pair_rows()
    sprung = np.any(a.contacts.shear != 0.0, axis=1)
    row_of = {(min(x, y), max(x, y)): x for x, y in
              zip(ids[rows[sprung]].tolist(), ids[a.contacts.partners[sprung]].tolist())}
    # b's springs carried by the old rows of their grains, c's by the grains' ids (the
    # path taken where grains came or went)
    for sim, old_ids in ((b, None), (c, ids)):
        sim.particles.position[:, 2] *= -1.0
        sim.neighbours.rebuild(sim.particles, sim.contacts, [], None, old_ids)  # planes: all
        sim.particles.position[:, 2] *= -1.0
        sim.contacts.reference_position = sim.particles.position.copy()
        sim.refresh()  # the masses follow the re-sorted rows
        new_ids, new_rows = sim.particles.ids, sim.contacts.pair_rows()
        swapped = sum(row_of.get((min(x, y), max(x, y)), x) != x for x, y in
                      zip(new_ids[new_rows].tolist(), new_ids[sim.contacts.partners].tolist()))
        assert len(row_of) > 50 and swapped > 20  # of 82 sprung contacts, 29 swapped
    for _ in range(20):
        for sim in (a, b, c):
            sim.run(until=At(step=sim.step + 1))
        oa = np.argsort(a.particles.ids)
        scale = np.abs(a.particles.force).max()
        for sim in (b, c):
            o = np.argsort(sim.particles.ids)
            assert np.abs(a.particles.force[oa] - sim.particles.force[o]).max() < 1e-9 * scale
    for sim in (b, c):
        o = np.argsort(sim.particles.ids)
        assert np.abs(a.particles.position[oa] - sim.particles.position[o]).max() < 1e-12


def test_tangential_history_survives_rebuilds(backend):
    """A grain pushed sideways on a resting one: forcing a rebuild (and a re-sort) at every
    step changes nothing in the trajectory."""
    def scene():
        r = 0.045
        p = ParticleState.spheres([[0.3, 0.3, r], [0.3 + 2 * r - 1e-4, 0.3, r], [0.5, 0.5, r]], r,
                                  2690.0, velocity=[[0, 0.2, 0], [0, -0.2, 0], [0, 0, 0]])
        return Simulation(p, LinearCoulomb(kn=8.1e6, friction=0.5),
                          planes=box_planes((0, 0, 0), (1, 1, 1)), safety=0.05, backend=backend)

    plain, forced = scene(), scene()
    plain.run(until=At(step=150))
    for _ in range(150):
        forced.neighbours.rebuild(forced.particles, forced.contacts, [], None)
        forced.run(until=At(step=forced.step + 1))
    assert forced.neighbours.rebuilds > 150 > plain.neighbours.rebuilds
    a, b = plain.particles, forced.particles
    oa, ob = np.argsort(a.ids), np.argsort(b.ids)
    assert np.abs(a.angular_velocity[oa]).max() > 1e-2  # friction really acted
    assert np.allclose(a.position[oa], b.position[ob], rtol=0, atol=1e-12)
    assert np.allclose(a.angular_velocity[oa], b.angular_velocity[ob], rtol=0, atol=1e-9)


def test_rebuild_only_when_the_skin_is_exceeded():
    """Grains at rest never trigger a rebuild; a grain moving past skin/2 does."""
    r = 0.045
    p = ParticleState.spheres([[0.2, 0.2, r], [0.6, 0.2, r]], r, 2690.0, velocity=[[0, 0, 0], [1.0, 0, 0]])
    sim = Simulation(p, LinearCoulomb(kn=8.1e6, friction=0.0), gravity=(0, 0, 0), skin=0.01,
                     safety=0.1)
    sim.run(until=At(seconds=0.0049))  # 4.9 mm < skin/2
    assert sim.neighbours.rebuilds == 1
    sim.run(until=At(seconds=0.0052))
    assert sim.neighbours.rebuilds == 2


def test_the_pair_buffer_holds_torques_only_once_a_grain_may_rotate():
    """Grains that cannot rotate leave the pairs' partner torques out of the buffer (3
    columns: half the memory the gather reads); an operation that frees their rotation
    widens it, and the sheared pair then spins its grains."""
    from rockimpact.flags import NO_ROTATION
    from rockimpact.triggers import At as AtStep

    p = ParticleState.spheres([[0.0, 0.0, 0.0], [0.0195, 0.0, 0.0]], 0.01, 2690.0,
                              rotation=False)
    p.velocity[1, 1] = 0.1  # sliding past each other, pressed together
    law = LinearCoulomb(kn_over_d=1e7, friction=0.5)
    sim = Simulation(p, law, gravity=(0.0, 0.0, 0.0), max_initial_overlap=0.1)
    sim.run(until=AtStep(step=3))
    assert sim.contacts.pair_force.shape == (1, 3)
    assert np.all(sim.particles.angular_velocity == 0.0)

    class FreeRotation:
        trigger = AtStep(step=4)

        def apply(self, s):
            s.particles.flags &= np.uint8(0xFF ^ NO_ROTATION)

    sim.operations.append(FreeRotation())
    sim.run(until=AtStep(step=8))
    assert sim.contacts.pair_force.shape == (1, 6)
    assert np.abs(sim.contacts.pair_force[0, 3:6]).max() > 0.0
    assert np.abs(sim.particles.angular_velocity[:, 2]).min() > 0.0  # both grains spin


def test_the_planes_are_looked_at_only_by_grains_within_reach(backend, monkeypatch):
    """A rebuild marks the (grain, plane) within r + skin (or holding a spring); a grain
    thrown at a wall from far beyond the skin is marked by a later rebuild before it
    arrives, and bounces off it to the last bit as where every grain looks at every plane
    (the NumPy twin reads no marks). A new list of planes marks every grain until the next
    rebuild."""
    from rockimpact.dem import neighbours

    def run():
        r = 0.045
        p = ParticleState.spheres([[0.5, 0.5, r], [0.2, 0.8, r]], r, 2690.0,
                                  velocity=[[0, 0, 0], [-2.0, 0, 0]])
        sim = Simulation(p, LinearCoulomb(kn=8.1e6, friction=0.35, restitution=0.5),
                         planes=box_planes((0, 0, 0), (1, 1, 1)), skin=0.01, safety=0.05,
                         backend=backend)
        near = sim.contacts.plane_near[np.argsort(sim.particles.ids)].copy()
        sim.run(until=At(seconds=0.15))  # 0.155 m at 2 m/s: at the wall x = 0 by 0.08 s
        return sim, near

    sim, near = run()
    assert near[:, 0].all()  # both on the floor (with a spring or within reach)
    assert not near[:, 1:].any()  # 0.155 m and more from every wall
    v = sim.particles.velocity[np.argsort(sim.particles.ids)]
    assert sim.neighbours.rebuilds > 15
    assert 0.3 < v[1, 0] / 2.0 < 0.6  # bounced back from x = 0 (restitution 0.5, friction)
    if backend == "numba":  # (the NumPy twin reads no marks)
        monkeypatch.setattr(neighbours, "planes_within_reach",
                            lambda pos, radius, *a: np.ones((len(pos), 5), np.uint8))
        every, _ = run()
        assert np.array_equal(every.contacts.plane_near, np.ones((2, 5), np.uint8))
        for name in ("position", "velocity"):
            assert np.array_equal(getattr(sim.particles, name), getattr(every.particles, name))
    sim.planes = box_planes((0, 0, 0), (2, 2, 2))
    assert sim.contacts.planes_near().all()


def test_fast_grains_get_their_own_skins_and_miss_no_contact(backend):
    """Grains thrown at 3-4 m/s into a resting bed and at a wall (as a block throws them):
    with their own skins (``fast_skin`` 5) the lists are rebuilt at most 0.6 as often as
    with one skin, every pair that touches at any step is in the list (brute force) and
    every grain on a plane is marked for it, and the grains move the same to round-off (the
    widening lists more pairs apart, which exert no force)."""
    rng = np.random.default_rng(7)
    r, side = 0.02, 0.3
    lattice = np.stack(np.meshgrid(np.arange(7), np.arange(7), indexing="ij"), -1)
    bed = np.column_stack([(lattice.reshape(-1, 2) + 0.5) * 2.05 * r + 0.005,
                           np.full(49, r)])
    # three into the bed, one at the wall x = side
    thrown = np.array([[0.05, 0.1, 0.12], [0.08, 0.2, 0.15], [0.25, 0.15, 0.1],
                       [0.2, 0.25, 0.2]])
    pos = np.vstack([bed, thrown])
    velocity = np.zeros_like(pos)
    velocity[49:] = [[3.0, 0.5, -2.0], [2.5, -0.5, -3.0], [-3.0, 0.2, -1.5], [4.0, 0, 0]]
    radius = np.r_[r * (0.9 + 0.1 * rng.random(49)), np.full(4, r)]

    def run(fast_skin):
        sim = Simulation(ParticleState.spheres(pos, radius, 2650.0, velocity=velocity),
                         LinearCoulomb(kn=2e5, friction=0.5, restitution=0.5),
                         planes=box_planes((0, 0, 0), (side, side, 1.0)), skin=0.002,
                         safety=0.2, backend=backend, fast_skin=fast_skin, fast_skin_steps=40)
        touched = 0
        while sim.time < 0.08:
            sim.run(until=At(step=sim.step + 1))
            p = sim.particles
            rows = sim.contacts.pair_rows()
            listed = set(zip(rows.tolist(), sim.contacts.partners.tolist()))
            touching = brute_force_pairs(p.position, p.radius, 0.0)
            assert touching <= listed, f"step {sim.step}: {touching - listed} not listed"
            touched += len(touching)
            near = sim.contacts.planes_near()
            points, normals = sim.forces.plane_geometry()
            gaps = p.position[:, None, :] - points[None]
            on = np.einsum("iwk,wk->iw", gaps, normals) < p.radius[:, None]
            assert np.all(near[on]), f"step {sim.step}: a grain on a plane not marked"
        return sim, touched

    one, touched = run(1.0)
    own, _ = run(5.0)
    assert touched > 300  # pair-steps: the thrown grains hit the bed and each other
    assert own.neighbours.rebuilds <= 0.6 * one.neighbours.rebuilds
    assert own.contacts.skin_weight.min() < 0.2  # some grains had over 2.2 half-skins
    a, b = one.particles, own.particles
    oa, ob = np.argsort(a.ids), np.argsort(b.ids)
    assert np.abs(a.velocity[oa]).max() > 0.5  # still moving: nothing came to rest yet
    assert np.allclose(a.position[oa], b.position[ob], rtol=0, atol=1e-10)
    assert np.allclose(a.velocity[oa], b.velocity[ob], rtol=0, atol=1e-7)


def test_a_list_pickled_before_the_fast_skins_keeps_one_skin():
    """A kept equilibrium or checkpoint of an older version holds a NeighbourList without
    the fast grains' settings: it comes back with one skin for every grain, and a bad
    setting is refused by name."""
    from rockimpact import ParameterError
    from rockimpact.dem.neighbours import NeighbourList

    old = NeighbourList(0.01, 0.04, kernels).__dict__.copy()
    del old["fast_skin"], old["fast_skin_steps"]
    back = NeighbourList.__new__(NeighbourList)
    back.__setstate__(old)
    assert back.fast_skin == 1.0 and back._skin_widening(np.full((3, 3), 10.0), 1e-3) is None
    back.set_fast_skin(2.0)
    widening = back._skin_widening(np.array([[10.0, 0, 0], [0.0, 0, 0]]), 1e-3)
    assert np.allclose(widening, [0.005, 0.0])  # capped at 2 half-skins; at rest: none
    with pytest.raises(ParameterError, match=r"fast_skin must be finite and >= 1, got 0.5 \[-\]"):
        back.set_fast_skin(0.5)
