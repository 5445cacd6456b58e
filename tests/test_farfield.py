"""The elastic far field: mesh, operators, waves, stability, absorption (validation.md 4)."""

import numpy as np
import pytest
import skfem
from skfem.models.elasticity import lame_parameters, linear_elasticity

from rockimpact import ElasticMaterial, NonFiniteError, ParameterError, TimeStepError
from rockimpact.farfield.absorbing import LysmerKuhlemeyer
from rockimpact.farfield.mesh import build_column_mesh, build_far_field_mesh
from rockimpact.farfield.operators import element_operator, lumped_mass
from rockimpact.farfield.solver import ElasticFD, ElasticFE
from rockimpact.roles import NodalLoads

FAR_FIELDS = {"fe": ElasticFE, "fd": ElasticFD}

MAT = ElasticMaterial(100e6, 0.25, 1720.0)


def test_paper_mesh_and_its_boundaries():
    m = build_far_field_mesh(4.0, 4.0, 0.5, thickness=6.0)
    assert (m.n_elements, m.n_nodes) == (19968, 22477)
    sizes = {k: len(v) for k, v in m.boundaries.items()}
    assert (sizes["absorbing"], sizes["interface"], sizes["top"]) == (3584, 320, 960)
    # interface normals point out of the far field, into the DEM box
    n = m.facet_normals("interface")
    mid = m.mesh.p[:, m.mesh.facets[:, m.boundaries["interface"]]].mean(axis=1).T
    assert np.all(np.einsum("kd,kd->k", n, -mid) > 0)
    assert np.allclose(m.facet_normals("absorbing_bottom"), [0, 0, -1])
    assert m.facet_areas("interface").sum() == pytest.approx(4 * 4 + 4 * 4 * 4)
    outer = build_far_field_mesh(4.0, 4.0, 0.5, outer=16.0)
    assert outer.n_nodes == m.n_nodes


@pytest.mark.parametrize("kwargs, match", [
    (dict(element_size=0.3, thickness=6.0), r"element_size 0.3 m must divide dem_width 4"),
    (dict(element_size=0.5, thickness=0.25), r"at least one element thick"),
    (dict(element_size=-0.5, thickness=6.0), r"element_size must be positive"),
])
def test_bad_mesh_input(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        build_far_field_mesh(4.0, 4.0, **kwargs)


@pytest.mark.parametrize("kind", ["hex", "tet"])
def test_element_operator_matches_scikit_fem_and_lumped_mass_sums_to_rho_v(kind):
    m = build_far_field_mesh(2.0, 1.0, 0.5, thickness=1.0, kind=kind)
    op = element_operator(m.mesh, MAT)
    element = skfem.ElementHex1() if kind == "hex" else skfem.ElementTetP1()
    basis = skfem.Basis(m.mesh, skfem.ElementVector(element), intorder=2)
    reference = linear_elasticity(*lame_parameters(MAT.young, MAT.poisson)).assemble(basis)
    assert abs(op.assemble() - reference).max() < 1e-12 * abs(reference).max()
    mass = lumped_mass(m.mesh, MAT.density, op.volumes)
    assert mass.sum() / 3 == pytest.approx(MAT.density * m.volume(), rel=1e-12)
    assert np.all(mass > 0)


def _rigid_modes(points):
    modes = []
    for k in range(3):
        t = np.zeros_like(points)
        t[:, k] = 1.0
        modes.append(t)
    for axis in np.eye(3):
        modes.append(np.cross(axis, points))
    return [m.ravel() for m in modes]


@pytest.mark.parametrize("kind, scheme", [("hex", "fe"), ("tet", "fe"), ("hex", "fd")])
def test_six_rigid_modes_and_the_patch_test(kind, scheme, backend):
    m = build_far_field_mesh(1.0, 1.0, 0.5, thickness=1.0, kind=kind)
    fe = FAR_FIELDS[scheme](m, MAT, backend=backend)
    x = m.mesh.p.T
    scale = abs(fe.stiffness).max()
    for r in _rigid_modes(x):
        assert np.abs(fe.internal_force(r)).max() < 1e-9 * scale * np.abs(r).max()
    # exactly six zero modes
    eig = np.linalg.eigvalsh(fe.stiffness.toarray())
    assert np.sum(eig < 1e-9 * eig.max()) == 6
    # uniform strain: no force inside, energy 1/2 eps:C:eps V
    rng = np.random.default_rng(0)
    a = rng.normal(size=(3, 3)) * 1e-4
    eps = 0.5 * (a + a.T)
    u = (x @ eps.T).ravel()
    f = fe.internal_force(u).reshape(-1, 3)
    boundary = np.unique(m.mesh.facets[:, m.mesh.boundary_facets()])
    interior = np.setdiff1d(np.arange(m.n_nodes), boundary)
    assert interior.size and np.abs(f[interior]).max() < 1e-9 * np.abs(f).max()
    sigma = MAT.lame_lambda * np.trace(eps) * np.eye(3) + 2 * MAT.shear_modulus * eps
    assert 0.5 * u @ fe.internal_force(u) == pytest.approx(0.5 * np.sum(sigma * eps) * m.volume(), rel=1e-10)


def peak_time(t, signal):
    """Time of the largest |signal|, refined by a parabola through its three samples."""
    k = int(np.argmax(np.abs(signal)))
    y0, y1, y2 = np.abs(signal[k - 1:k + 2])
    return t[k] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2) * (t[k + 1] - t[k])


def _column(components_free, h=0.25, length=60.0, absorber=True, backend="numba", scheme="fe"):
    col = build_column_mesh(length, h)
    fe = FAR_FIELDS[scheme](col, MAT, absorber=LysmerKuhlemeyer() if absorber else None,
                            backend=backend)
    fixed = [c for c in range(3) if c not in components_free]
    fe.fix_dofs(fe.dofs_of(np.arange(col.n_nodes), fixed))
    return col, fe


def _pulse(fe, col, component, duration=0.01, t_end=0.3, receivers=(-10.0, -30.0)):
    """A smooth surface pulse (sin^2, ``duration`` s); velocity histories at depths."""
    top = col.boundary_nodes("top")
    p = col.mesh.p
    axis = (np.abs(p[0]) + np.abs(p[1])) < 1e-9
    rec = [int(np.flatnonzero(axis & (np.abs(p[2] - z) < 1e-9))[0]) for z in receivers]
    dt = 0.9 * fe.stable_time_step()
    hist, energies = [], []
    direction = np.zeros(3)
    direction[component] = -1e4 / len(top)
    while fe.time < t_end:
        s = np.sin(np.pi * fe.time / duration) ** 2 if fe.time < duration else 0.0
        fe.advance(dt, NodalLoads(top, np.tile(direction * s, (len(top), 1))))
        hist.append([fe.time] + [fe.v[3 * r + component] for r in rec])
        energies.append(fe.energy())
    return np.array(hist), energies


@pytest.mark.parametrize("scheme", ["fe", "fd"])
@pytest.mark.parametrize("component, speed", [(2, MAT.p_wave_speed), (0, MAT.s_wave_speed)])
def test_wave_speeds_by_time_of_flight(component, speed, scheme):
    """P (rollers) and S (shear column) pulses between receivers 20 m apart: within 2 % of
    264.1 and 152.5 m/s, for both operators."""
    assert (MAT.p_wave_speed, MAT.s_wave_speed) == (pytest.approx(264.1, abs=0.05),
                                                    pytest.approx(152.5, abs=0.05))
    col, fe = _column((component,), scheme=scheme)
    hist, _ = _pulse(fe, col, component, duration=0.02)
    t1, t2 = peak_time(hist[:, 0], hist[:, 1]), peak_time(hist[:, 0], hist[:, 2])
    assert 20.0 / (t2 - t1) == pytest.approx(speed, rel=2e-2)


@pytest.mark.parametrize("scheme", ["fe", "fd"])
def test_dashpots_absorb_a_normal_pulse_and_the_ledger_is_exact(backend, scheme):
    """Normal incidence on the Lysmer-Kuhlemeyer base: at most 1 % of the work put in stays
    in the column; kinetic + strain + dashpot - work is constant to round-off."""
    col, fe = _column((2,), backend=backend, scheme=scheme)
    _, energies = _pulse(fe, col, 2, t_end=0.35)
    balance = np.array([e.balance for e in energies])
    work = energies[-1].external_work
    assert np.abs(balance).max() < 1e-9 * work
    left = energies[-1].kinetic + energies[-1].strain
    assert left < 1e-2 * work
    assert energies[-1].dashpot == pytest.approx(work, rel=1e-2)


@pytest.mark.parametrize("scheme", ["fe", "fd"])
def test_stable_below_the_computed_step_and_unstable_above(scheme):
    m = build_far_field_mesh(1.0, 1.0, 0.5, thickness=1.0)
    rng = np.random.default_rng(1)
    u0 = rng.normal(size=3 * m.n_nodes) * 1e-6
    fe = FAR_FIELDS[scheme](m, MAT)
    fe.u[...] = u0
    dt = 0.9 * fe.stable_time_step()
    fe.advance(dt)
    e0 = fe.energy().balance
    for _ in range(3000):
        fe.advance(dt)
    assert fe.energy().balance == pytest.approx(e0, rel=1e-9)
    assert fe.energy().kinetic < 2 * e0
    fe = FAR_FIELDS[scheme](m, MAT)
    fe.u[...] = u0
    with pytest.raises(NonFiniteError, match=r"far field step \d+: velocity of node"):
        with np.errstate(all="ignore"):
            for _ in range(3000):
                fe.advance(1.05 * fe.stable_time_step())
    assert fe.stable_time_step() * MAT.p_wave_speed / 0.5 == pytest.approx(0.98, abs=0.03)
    with pytest.raises(TimeStepError):
        fe.run(1.01 * fe.stable_time_step(), 1)


def test_backends_give_the_same_internal_force():
    m = build_far_field_mesh(1.0, 1.0, 0.5, thickness=1.0)
    u = np.random.default_rng(2).normal(size=3 * m.n_nodes)
    a, b = ElasticFE(m, MAT, backend="numpy"), ElasticFE(m, MAT, backend="numba")
    assert np.allclose(a.internal_force(u), b.internal_force(u), rtol=1e-12, atol=1e-6)
    assert np.allclose(a.internal_force(u), a.stiffness @ u, rtol=1e-12, atol=1e-6)


def _receiver_error(scheme, h, duration=0.04, depth=10.0):
    """Relative L2 error of the particle velocity 10 m down a roller column under a
    surface traction pulse sigma(t), against the 1-D solution v = sigma(t - d/c_p)/(rho c_p)."""
    col, fe = _column((2,), h=h, length=40.0, scheme=scheme)
    top = col.boundary_nodes("top")
    p = col.mesh.p
    rec = int(np.flatnonzero((np.abs(p[0]) + np.abs(p[1]) < 1e-9) & (np.abs(p[2] + depth) < 1e-9))[0])
    area = h * h
    dt = 0.5 * fe.stable_time_step()
    t, v = [], []
    while fe.time < 0.15:
        s = np.sin(np.pi * fe.time / duration) ** 2 if fe.time < duration else 0.0
        fe.advance(dt, NodalLoads(top, np.tile([0.0, 0.0, -1e4 * s / len(top)], (len(top), 1))))
        t.append(fe.time - 0.5 * dt)  # v lives at the half step
        v.append(fe.v[3 * rec + 2])
    t, v = np.array(t), np.array(v)
    tau = t - depth / MAT.p_wave_speed
    sigma = np.where((tau > 0) & (tau < duration), 1e4 / area * np.sin(np.pi * tau / duration) ** 2, 0.0)
    exact = -sigma / (MAT.density * MAT.p_wave_speed)
    return np.linalg.norm(v - exact) / np.linalg.norm(exact), v


def test_fe_and_fd_agree_and_both_converge_at_second_order():
    """Column pulse: FE and FD differ by no more than their own discretisation error, and
    both errors fall at the declared order 2 (a factor ~4 per halving of h)."""
    errors = {s: [_receiver_error(s, h)[0] for h in (1.0, 0.5, 0.25)] for s in ("fe", "fd")}
    for scheme, e in errors.items():
        orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
        assert np.all(orders > 1.6), (scheme, e, orders)
    e_fe, v_fe = _receiver_error("fe", 0.5)
    e_fd, v_fd = _receiver_error("fd", 0.5)
    assert np.linalg.norm(v_fe - v_fd) / np.linalg.norm(v_fe) <= 2 * max(e_fe, e_fd)


@pytest.mark.parametrize("scheme", ["fe", "fd"])
def test_geostatic_start_is_in_equilibrium_and_stays_at_rest(scheme):
    """K0 = 0.9 initial stress: residual below 1e-8 of f_sigma0; the fixed faces carry the far
    field's weight plus the DEM overburden on the interface; after the switch to dashpots
    (reactions applied, edges pinned) nothing moves over 500 steps (|v| < 1e-9 m/s), while
    dropping the reactions makes the base sag visibly."""
    from rockimpact.farfield.geostatic import start_geostatic, switch_to_absorbing

    m = build_far_field_mesh(2.0, 2.0, 0.5, thickness=2.0)
    fe = FAR_FIELDS[scheme](m, MAT)
    state = start_geostatic(fe, 0.9)
    assert state.residual < 1e-8
    weight = fe.mass[2::3].sum() * 9.81
    overburden = MAT.density * 9.81 * 2.0 * 2.0**2  # sigma_v at the DEM box base x its area
    assert state.reactions[2::3].sum() == pytest.approx(weight + overburden, rel=1e-10)
    switch_to_absorbing(fe, state.reactions, LysmerKuhlemeyer())
    dt = 0.9 * fe.stable_time_step()
    for _ in range(500):
        fe.advance(dt)
        assert np.abs(fe.v).max() < 1e-9
    sagging = FAR_FIELDS[scheme](m, MAT)
    state = start_geostatic(sagging, 0.9)
    switch_to_absorbing(sagging, state.reactions, LysmerKuhlemeyer())
    sagging.add_static_load(-state.reactions)  # forget the reactions
    for _ in range(100):
        sagging.advance(dt)
    assert np.abs(sagging.v).max() > 1e-3  # millimetres per second, a million times more


def test_far_field_xdmf_series_is_readable(tmp_path, monkeypatch):
    """Frames written into a sub-folder (meshio's h5-location bug) read back with meshio."""
    import meshio

    from rockimpact.io.paraview import XdmfSeries

    monkeypatch.chdir(tmp_path)
    m = build_far_field_mesh(1.0, 1.0, 0.5, thickness=0.5)
    fe = ElasticFE(m, MAT)
    series = XdmfSeries(tmp_path / "out" / "sub" / "ff.xdmf", m, frames_per_file=3)
    for k in range(5):
        fe.u[:] = k * 1e-3
        series.write(0.01 * k, {"displacement": fe.node_displacement()})
    series.close()
    assert len(series.files) == 2 and not list(tmp_path.glob("*.h5"))
    frames = []
    for f in series.files:
        with meshio.xdmf.TimeSeriesReader(str(f)) as reader:
            points, cells = reader.read_points_cells()
            for k in range(reader.num_steps):
                t, pd, _ = reader.read_data(k)
                frames.append((t, pd["displacement"][0, 0]))
    assert [round(t, 6) for t, _ in frames] == [0.0, 0.01, 0.02, 0.03, 0.04]
    assert frames[-1][1] == pytest.approx(4e-3)
    assert points.shape[0] == m.n_nodes


@pytest.mark.parametrize("name, b", [("paper_b4_L6_l0.5.vtu", 4.0), ("appendix_b3_L6_l0.5.vtu", 3.0)])
def test_prepared_meshes_match_a_fresh_build(name, b):
    from pathlib import Path

    from rockimpact.farfield.mesh import FarFieldMesh

    stored = FarFieldMesh.load(Path(__file__).parents[1] / "meshes" / name)
    fresh = build_far_field_mesh(b, b, 0.5, thickness=6.0)
    assert np.allclose(stored.mesh.p, fresh.mesh.p)
    assert np.array_equal(np.sort(stored.mesh.t, axis=0), np.sort(fresh.mesh.t, axis=0))
    assert stored.boundaries.keys() == fresh.boundaries.keys()
    for key in fresh.boundaries:
        a = np.sort(np.sort(stored.mesh.facets[:, stored.boundaries[key]], axis=0), axis=1)
        c = np.sort(np.sort(fresh.mesh.facets[:, fresh.boundaries[key]], axis=0), axis=1)
        assert np.array_equal(a, c), key
    # the loaded mesh gives the same far field
    k_stored = element_operator(stored.mesh, MAT).assemble()
    assert abs(k_stored).sum() == pytest.approx(abs(element_operator(fresh.mesh, MAT).assemble()).sum())


def test_far_field_runs_in_a_simulation_and_is_written_on_a_trigger(tmp_path):
    """A Simulation with a far field (no coupler yet) advances it every step on the shared
    clock, takes the far field's stable step into its critical step, and the writer records
    it on its trigger."""
    import meshio

    from rockimpact import At, Every, LinearCoulomb, ParticleState, Simulation
    from rockimpact.io.paraview import FarFieldWriter

    m = build_far_field_mesh(1.0, 1.0, 0.5, thickness=0.5)
    fe = ElasticFE(m, MAT)
    fe.u[:] = np.random.default_rng(3).normal(size=fe.n_dofs) * 1e-6
    grains = ParticleState.spheres([[0, 0, 5.0]], 0.045, 2690.0)
    writer = FarFieldWriter(tmp_path / "ff.xdmf", m, trigger=Every(steps=5))
    sim = Simulation(grains, LinearCoulomb(kn=8.1e6), farfield=fe, recorders=[writer])
    assert sim.dt_critical <= fe.stable_time_step()
    sim.run(until=At(step=20))
    assert fe.steps == 20 and fe.time == pytest.approx(sim.time)
    with meshio.xdmf.TimeSeriesReader(str(writer.series.files[0])) as reader:
        reader.read_points_cells()
        assert reader.num_steps == 4
        _, data, _ = reader.read_data(3)
    assert np.allclose(data["displacement"], fe.node_displacement())
