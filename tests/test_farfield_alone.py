"""The far field on its own: a plain box, rollers, prescribed motion, tied patches, named
loads, the static solve and the element bound of the stable step, against closed forms."""

import numpy as np
import pytest
import skfem
from skfem.models.elasticity import lame_parameters, linear_elasticity

from rockimpact import ElasticMaterial, ParameterError
from rockimpact.constants import GRAVITY
from rockimpact.farfield.absorbing import LysmerKuhlemeyer
from rockimpact.farfield.conditions import PrescribedDisplacement, PrescribedVelocity, TiedPatch
from rockimpact.farfield.mesh import build_box_mesh, build_far_field_mesh
from rockimpact.farfield.operators import Elements, FlacZones, element_operator
from rockimpact.farfield.solver import ElasticFD, ElasticFE
from rockimpact.roles import NodalLoads

MAT = ElasticMaterial(100e6, 0.25, 1720.0)
M = MAT.p_wave_modulus  # the oedometric modulus lambda + 2 mu [Pa]
SCHEMES = {"fe": ElasticFE, "fd": ElasticFD}


def _oedometer(scheme="fe", h=0.5, depth=4.0, width=1.0, absorber=None, backend="numba"):
    """A column of continuum that deforms in z only: rollers on the four sides, the base
    fixed."""
    mesh = build_box_mesh(width, depth, h)
    ff = SCHEMES[scheme](mesh, MAT, absorber=absorber, backend=backend)
    for side in ("absorbing_xmin", "absorbing_xmax", "absorbing_ymin", "absorbing_ymax"):
        ff.roller(side)
    ff.fix("absorbing_bottom")
    return mesh, ff


def _graded_mesh():
    x = np.cumsum(np.r_[0.0, 0.2 * 1.3 ** np.arange(5)])
    return skfem.MeshHex.init_tensor(x, x[:4], -x[::-1])


def test_box_mesh_faces_areas_and_volume():
    mesh = build_box_mesh(2.0, 1.5, 0.5, length=3.0)
    assert mesh.n_elements == 4 * 6 * 3 and mesh.volume() == pytest.approx(9.0)
    areas = {name: mesh.facet_areas(name).sum() for name in mesh.boundaries}
    assert areas == pytest.approx({"top": 6.0, "absorbing_bottom": 6.0, "absorbing_xmin": 4.5,
                                   "absorbing_xmax": 4.5, "absorbing_ymin": 3.0,
                                   "absorbing_ymax": 3.0, "absorbing": 21.0})
    normals = mesh.facet_normals("absorbing_xmin")
    assert np.allclose(normals, [-1.0, 0.0, 0.0])
    with pytest.raises(ParameterError, match=r"element_size 0.3 m must divide width 2 \[m\]"):
        build_box_mesh(2.0, 1.5, 0.3)
    with pytest.raises(ParameterError, match="depth"):
        build_box_mesh(2.0, -1.0, 0.5)


@pytest.mark.parametrize("discretisation", [Elements(), FlacZones()])
def test_graded_elements_match_the_reference_and_pass_the_patch_test(discretisation):
    """On a graded mesh (a shape per element) the vectorised matrices equal scikit-fem's
    (FE), and both operators hold the six rigid modes and a uniform strain exactly."""
    mesh = _graded_mesh()
    op = element_operator(mesh, MAT, discretisation)
    assert len(op.matrices) == mesh.t.shape[1]  # every element its own shape
    k = op.assemble()
    if isinstance(discretisation, Elements):
        basis = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementHex1()), intorder=2)
        reference = linear_elasticity(*lame_parameters(MAT.young, MAT.poisson)).assemble(basis)
        assert abs(k - reference).max() < 1e-12 * abs(reference).max()
    x = mesh.p.T
    eps = np.array([[1.0, 0.3, -0.2], [0.3, -0.5, 0.1], [-0.2, 0.1, 0.7]]) * 1e-4
    u = (x @ eps.T).ravel()
    f = (k @ u).reshape(-1, 3)
    interior = np.setdiff1d(np.arange(len(x)), np.unique(mesh.facets[:, mesh.boundary_facets()]))
    assert interior.size and np.abs(f[interior]).max() < 1e-9 * np.abs(f).max()
    sigma = MAT.lame_lambda * np.trace(eps) * np.eye(3) + 2 * MAT.shear_modulus * eps
    volume = np.prod(x.max(axis=0) - x.min(axis=0))
    assert 0.5 * u @ (k @ u) == pytest.approx(0.5 * np.sum(sigma * eps) * volume, rel=1e-10)


@pytest.mark.parametrize("scheme", ["fe", "fd"])
def test_oedometric_settlement_under_gravity_is_exact(scheme):
    """Rollers on the sides, base fixed, gravity as a named load: the static solve gives
    u_z(z) = rho g (z^2 - H^2) / (2 M) at every node (linear elements are nodally exact
    in 1-D), and a load on the surface adds q (z + H) / M."""
    depth = 4.0
    mesh, ff = _oedometer(scheme, depth=depth)
    nodes = np.arange(mesh.n_nodes)
    ff.set_load("gravity", nodes, np.c_[np.zeros((len(nodes), 2)), -ff.mass[2::3] * GRAVITY])
    z = mesh.mesh.p[2]
    u = ff.solve_static()
    exact = MAT.density * GRAVITY * (z**2 - depth**2) / (2 * M)
    assert np.allclose(u[:, 2], exact, rtol=0, atol=1e-10 * abs(exact).max())
    assert np.abs(u[:, :2]).max() < 1e-12 * abs(exact).max()
    q = 2.0e4  # [Pa] on the 1 m2 surface
    top = mesh.boundary_nodes("top")
    weights = np.bincount(mesh.mesh.facets[:, mesh.boundaries["top"]].ravel(),
                          np.tile(mesh.facet_areas("top") / 4, 4),
                          minlength=mesh.n_nodes)[top]
    ff.set_load("surcharge", top, np.c_[np.zeros((len(top), 2)), -q * weights])
    u = ff.solve_static()
    assert np.allclose(u[:, 2], exact - q * (z + depth) / M, rtol=0, atol=1e-10 * abs(exact).max())
    ff.remove_load("surcharge")
    assert np.allclose(ff.solve_static()[:, 2], exact, rtol=0, atol=1e-10 * abs(exact).max())
    # the equilibrium stays at rest when stepped
    for _ in range(50):
        ff.advance(0.5 * ff.stable_time_step())
    assert np.abs(ff.v).max() < 1e-9


def test_a_tied_footing_and_a_prescribed_settlement_are_the_same_problem():
    """A rigid footing (a tied patch of the top's middle nodes) under a load P settles by
    delta; prescribing delta on the same nodes takes the force P back (uniqueness of the
    elastic solution), and the footing's nodes all move by the same amount."""
    mesh, ff = _oedometer(width=2.0, depth=2.0)
    x, y, z = mesh.mesh.p
    patch = np.flatnonzero((np.abs(z) < 1e-9) & (np.abs(x) < 0.51) & (np.abs(y) < 0.51))
    ff.constrain(TiedPatch(patch, components=(2,)))
    load = 5.0e4  # [N]
    ff.set_load("footing", patch, [0.0, 0.0, -load / len(patch)])
    u = ff.solve_static()
    delta = u[patch, 2]
    assert np.ptp(delta) < 1e-14 and delta[0] < 0
    other = SCHEMES["fe"](mesh, MAT)
    for side in ("absorbing_xmin", "absorbing_xmax", "absorbing_ymin", "absorbing_ymax"):
        other.roller(side)
    other.fix("absorbing_bottom")
    other.constrain(PrescribedDisplacement(other.dofs_of(patch, (2,)), delta[0]))
    u2 = other.solve_static()
    pushed = (other.stiffness @ other.u)[other.dofs_of(patch, (2,))].sum()  # K u: the load
    assert pushed == pytest.approx(-load, rel=1e-9)
    assert np.allclose(u2, u, rtol=0, atol=1e-12 * abs(delta[0]))


@pytest.mark.parametrize("scheme", ["fe", "fd"])
def test_a_prescribed_surface_velocity_sends_a_wave_of_stress_rho_c_v(scheme, backend):
    """Pushing the surface of a roller column at v0 sends a plane P wave: the force it
    takes is rho c_p v0 A (the impedance), the velocity under it v0, and the ledger -
    kinetic + strain + dashpot - (the loads' and the prescribed motion's work) - holds
    to round-off. The base absorbs: nothing comes back."""
    h, depth, v0 = 0.25, 20.0, -0.01
    mesh, ff = _oedometer(scheme, h=h, depth=depth, width=h,
                          absorber=LysmerKuhlemeyer(faces=("absorbing_bottom",)),
                          backend=backend)
    ff.release(keep=ff.dofs_of(np.arange(mesh.n_nodes), (0, 1)))  # base free, dashpots
    top = mesh.boundary_nodes("top")
    ramp = 0.005  # [s], a smooth start
    ff.constrain(PrescribedVelocity(ff.dofs_of(top, (2,)),
                                    lambda t: v0 * min(t / ramp, 1.0)))
    dt = 0.5 * ff.stable_time_step()
    forces, balance = [], []
    while ff.time < 0.06:  # the front reaches 15.8 m, short of the base
        ff.advance(dt)
        if ff.time > 0.02:
            forces.append(ff.constraint_forces()[ff.dofs_of(top, (2,))].sum())
        balance.append(ff.energy().balance)
    impedance = MAT.density * MAT.p_wave_speed * h * h * v0
    assert np.mean(forces) == pytest.approx(impedance, rel=0.02)
    assert np.abs(balance).max() < 1e-9 * ff.energy().kinetic
    rec = int(np.flatnonzero((np.abs(mesh.mesh.p[2] + 5.0) < 1e-9))[0])
    assert ff.v[3 * rec + 2] == pytest.approx(v0, rel=0.02)


def test_a_tied_plate_moves_as_one_body_and_the_ledger_closes(backend):
    """A plate of the top's nodes tied in z, pushed by a force on one corner only: its
    nodes keep one velocity, and the ledger holds to round-off."""
    mesh, ff = _oedometer(width=1.0, depth=2.0, backend=backend)
    top = mesh.boundary_nodes("top")
    ff.constrain(TiedPatch(top, components=(2,)))
    dt = 0.5 * ff.stable_time_step()
    push = NodalLoads(top[:1], np.array([[0.0, 0.0, -1.0e4]]))
    balance = []
    for _ in range(400):
        ff.advance(dt, push)
        assert np.ptp(ff.v[ff.dofs_of(top, (2,))]) < 1e-15
        balance.append(ff.energy().balance)
    assert np.abs(balance).max() < 1e-9 * ff.energy().external_work
    assert ff.constraint_forces()[ff.dofs_of(top, (2,))].sum() == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("kind, scheme", [("hex", "fe"), ("tet", "fe"), ("hex", "fd")])
def test_element_bound_lies_below_the_exact_stable_step(kind, scheme):
    mesh = build_far_field_mesh(1.0, 1.0, 0.5, thickness=1.0, kind=kind)
    ff = SCHEMES[scheme](mesh, MAT)
    bound, exact = ff.stable_time_step_bound(), ff.stable_time_step()
    assert 0.7 * exact < bound <= exact


def test_bad_conditions_and_loads_are_refused_by_name():
    mesh, ff = _oedometer()
    with pytest.raises(ParameterError, match=r"load 'p': force must be finite, of shape \(3,\)"):
        ff.set_load("p", [0, 1], np.ones((3, 3)))
    with pytest.raises(ParameterError, match="no load named 'q'"):
        ff.remove_load("q")
    with pytest.raises(ParameterError, match=r"velocity at t = 0 s is not finite \[m/s\]"):
        PrescribedVelocity([2], np.nan)
    with pytest.raises(ParameterError, match="a tied patch needs at least two nodes"):
        TiedPatch([3])
    with pytest.raises(ParameterError, match="far field has"):
        ff.constrain(PrescribedDisplacement([10**7], 0.0))
    ff.constrain(PrescribedVelocity(ff.dofs_of([0], (2,)), 0.1))
    with pytest.raises(ParameterError, match="prescribed velocity has no static meaning"):
        ff.solve_static()
    loose = ElasticFE(build_box_mesh(1.0, 1.0, 0.5), MAT)
    loose.set_load("p", [0], [0.0, 0.0, -1.0])
    with pytest.raises(ParameterError, match="not held"):
        loose.solve_static()


def test_mass_proportional_damping_decays_a_mode_at_its_rate_and_combines():
    """c = omega m on an undamped-elastic box: the kinetic + strain energy of any motion
    decays as exp(-omega t) on average (every mode's ratio is omega / (2 omega_k)), and
    the dashpots add to it, dof by dof."""
    from rockimpact.farfield.absorbing import CombinedDamping, MassProportionalDamping

    mesh, ff = _oedometer(depth=2.0)
    omega = 20.0  # [1/s]
    ff.set_damping(MassProportionalDamping(omega))
    ff.u.reshape(-1, 3)[:, 2] = 1e-4 * np.cos(np.pi * mesh.mesh.p[2] / 4.0)  # 0 at the base
    dt = 0.5 * ff.stable_time_step()
    energy = []
    while ff.time < 0.2:
        ff.advance(dt)
        energy.append(ff.energy().kinetic + ff.energy().strain)
    # the lowest oedometric mode, u ~ cos(pi z / 2H): omega_1 = pi c / 2H = 207 /s >> 20 /s
    assert energy[-1] / energy[0] == pytest.approx(np.exp(-omega * (ff.time - dt)), rel=0.1)
    both = CombinedDamping(LysmerKuhlemeyer(), MassProportionalDamping(omega))
    parts = (LysmerKuhlemeyer().coefficients(mesh, MAT, ff.mass) + omega * ff.mass)
    assert np.array_equal(both.coefficients(mesh, MAT, ff.mass), parts)


def test_threads_never_change_the_far_field_and_workers_share_the_cores():
    """Large far fields run their kernel in parallel, small ones on one thread: both give
    the NumPy reference's force; a worker's environment divides the cores among workers."""
    import numba

    from rockimpact import parallel
    from rockimpact.farfield.solver import SERIAL_BELOW

    for width in (1.0, 6.0):
        mesh = build_box_mesh(width, 3.0, 0.25)
        u = np.random.default_rng(3).normal(size=3 * mesh.n_nodes)
        forces = [ElasticFE(mesh, MAT, backend=b).internal_force(u) for b in ("numpy", "numba")]
        assert np.allclose(*forces, rtol=1e-12, atol=1e-9 * np.abs(forces[0]).max())
    assert build_box_mesh(1.0, 3.0, 0.25).n_elements < SERIAL_BELOW < mesh.n_elements
    before = numba.get_num_threads()
    with parallel.at_most(1):
        assert numba.get_num_threads() == 1
    assert numba.get_num_threads() == before
    env = parallel.worker_environment(4, cores=2)
    assert env == {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OMP_WAIT_POLICY": "PASSIVE"}
    assert parallel.worker_environment(2, cores=16)["NUMBA_NUM_THREADS"] == "8"


def test_the_eigenvalue_solve_is_skipped_where_the_grains_set_the_step(monkeypatch):
    """The exact stable step costs a global eigenvalue solve; where the element bound is
    already above the grains' step it is never computed, and the step is the grains'."""
    from rockimpact.dem.checks import FAR_FIELD_MARGIN, critical_time_step
    from rockimpact.dem.laws.linear import LinearCoulomb
    from rockimpact.state import ParticleState

    ff = ElasticFE(build_box_mesh(1.0, 1.0, 0.5), MAT)
    grains = ParticleState.spheres(np.zeros((1, 3)), 0.01, density=2650.0)
    law = LinearCoulomb(kn=1e8)
    grain_step = law.critical_time_step(0.01, float(grains.mass[0]))
    monkeypatch.setattr(ff, "stable_time_step", lambda: pytest.fail("eigen-solve not needed"))
    assert critical_time_step(law, grains, ff) == (grain_step, "lightest grain")
    monkeypatch.undo()
    dt, reason = critical_time_step(law, grains, ff, subcycle=10**6)
    assert (dt, reason) == (FAR_FIELD_MARGIN * ff.stable_time_step() / 10**6, "far field")
