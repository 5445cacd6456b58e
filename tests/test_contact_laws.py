"""Contact laws against analytic solutions (reference/validation.md, sections 3 and 5)."""

import math

import numpy as np
import pytest

from rockimpact import (At, HertzMindlin, LinearCoulomb, ParameterError, ParticleState, Plane,
                        Simulation, sphere_block)
from rockimpact.dem.laws import damping_ratio, restitution_from_damping
from rockimpact.state import FIXED

from helpers import collide, two_grains

R50 = 0.045  # D50 grain [m]
RHO = 2690.0
KN = 8.1e6  # 90 MPa x D50 [N/m]


def test_linear_undamped_collision(backend):
    """V2: t_c = pi sqrt(m*/k), delta_max = v sqrt(m*/k), F_max = v sqrt(m* k), e = 1."""
    p = two_grains(R50, RHO, gap=1e-4, v_rel=1.0)
    m_eff = p.mass[0] / 2
    sim = Simulation(p, LinearCoulomb(kn=KN), gravity=(0, 0, 0), safety=0.02, backend=backend)
    t_c, d_max, f_max, v_out = collide(sim, R50, 2e-3)
    assert t_c == pytest.approx(math.pi * math.sqrt(m_eff / KN), rel=1e-2)
    assert t_c == pytest.approx(0.791e-3, rel=1e-2)
    assert d_max == pytest.approx(math.sqrt(m_eff / KN), rel=1e-2)
    assert f_max == pytest.approx(math.sqrt(m_eff * KN), rel=1e-2)
    assert f_max == pytest.approx(2039, rel=1e-2)
    assert abs(v_out - 1.0) < 2e-3


def test_size_scaled_stiffness_matches_constant_for_equal_grains(backend):
    """kn = 4 (Kn/D) R* equals (Kn/D) D for two equal grains: same collision."""
    p = two_grains(R50, RHO, gap=1e-4, v_rel=1.0)
    sim = Simulation(p, LinearCoulomb(kn_over_d=90e6), gravity=(0, 0, 0), safety=0.02,
                     backend=backend)
    _, _, f_max, _ = collide(sim, R50, 2e-3)
    assert f_max == pytest.approx(math.sqrt(p.mass[0] / 2 * KN), rel=1e-2)


#: Damped laws at the default step (safety 0.1 of the critical one): a constant k_n gives
#: 22 steps per grain-grain contact (the issue 16 case), K_n/D 31, Hertz about 20 at 5 m/s.
DAMPED_LAWS = {"linear k_n": (LinearCoulomb(kn=KN), 1.0),
               "linear K_n/D": (LinearCoulomb(kn_over_d=90e6), 1.0),
               "Hertz-Mindlin": (HertzMindlin(young=70e6, poisson=0.25), 5.0)}
GAP = 3e-3  # [m] several steps of approach: the first contact step is a real one


def _rebound(sim, speed, separated):
    """Run until ``separated(sim)``; the normal rebound speed over ``speed`` [-]."""
    while not separated(sim):
        sim.run(until=At(step=sim.step + 20))
    v = sim.particles.velocity[np.argsort(sim.particles.ids)]
    return float(np.linalg.norm(v[-1] - v[0]) if len(v) == 2 else v[0, 2]) / speed


def _damped_collision(law, partner, speed, backend):
    if partner == "grain":
        p = two_grains(R50, RHO, gap=GAP, v_rel=speed)
        sim = Simulation(p, law, gravity=(0, 0, 0), backend=backend)
        def apart(s):  # moving apart, and as far as at the start
            order = np.argsort(s.particles.ids)
            x, v = s.particles.position[order, 0], s.particles.velocity[order, 0]
            return v[1] > v[0] and x[1] - x[0] > 2 * R50 + GAP
        m_eff = p.mass[0] / 2
    else:
        p = ParticleState.spheres([[0, 0, R50 + GAP]], R50, RHO, velocity=[[0, 0, -speed]])
        sim = Simulation(p, law, planes=[Plane((0, 0, 0), (0, 0, 1))], gravity=(0, 0, 0),
                         backend=backend)
        def apart(s):
            return s.particles.velocity[0, 2] > 0 and s.particles.position[0, 2] > R50 + GAP
        m_eff = p.mass[0]
    return sim, _rebound(sim, speed, apart), m_eff


@pytest.mark.parametrize("partner", ["grain", "wall"])
@pytest.mark.parametrize("name", list(DAMPED_LAWS))
def test_restitution_at_the_default_step(backend, name, partner):
    """V3 at the default step: a dashpot set from e rebounds at e within 1 % for
    e = 0.2-0.9 (linear: zeta = -ln e / sqrt(pi^2 + ln^2 e), 0.21545 for 0.5; Hertz: the
    same beta with c_n = 2 sqrt(5/6) beta sqrt(S_n m*), which unclipped gives e exactly).
    The half-step dashpot gave 0.170 for 0.2 with a constant k_n (issue 16). What the
    dashpot took is in the ledger, and the ledger closes (to 0.6 % of the energy at
    e = 0.2, 0.12 % at half the step: second order)."""
    assert damping_ratio(0.5) == pytest.approx(0.21545, abs=1e-5)
    base, speed = DAMPED_LAWS[name]
    for e in (0.2, 0.3, 0.5, 0.7, 0.9):
        assert restitution_from_damping(damping_ratio(e)) == pytest.approx(e, rel=1e-12)
        sim, rebound, m_eff = _damped_collision(base.replace(restitution=e), partner, speed,
                                                backend)
        assert rebound == pytest.approx(e, rel=1e-2), f"e = {e}"
        budget, e_in = sim.energy(), 0.5 * m_eff * speed**2
        assert budget.damping == pytest.approx(e_in * (1 - rebound**2), abs=1e-2 * e_in)
        assert abs(budget.error) < 1e-2 * e_in  # second order: 0.6 % at e = 0.2


def test_an_unknown_dashpot_is_refused_by_name():
    with pytest.raises(ParameterError, match=r"dashpot must be one of \['second-order', "
                                             r"'half-step'\], got 'implicit'"):
        LinearCoulomb(kn=KN, restitution=0.5, dashpot="implicit")
    with pytest.raises(ParameterError, match="dashpot must be one of"):
        HertzMindlin(young=70e6, poisson=0.25, dashpot="")


@pytest.mark.parametrize("dashpot, k", [("second-order", 2), ("half-step", 1)])
@pytest.mark.parametrize("over_critical, stable", [(1.9, True), (2.1, False)])
def test_the_critical_step_carries_the_dashpot(backend, dashpot, k, over_critical, stable):
    """A dashpot fed the predicted end-of-step velocity lowers the stable step of a contact
    from omega dt = 2 to 2 (sqrt(1 + 4 zeta^2) - 2 zeta) (0.65 for e = 0.05, zeta = 0.69),
    the half-step one to Belytschko's 2 (sqrt(1 + zeta^2) - zeta) (1.05), and the law's
    critical step carries that factor: a grain resting on a wall (constant k_n, m* = m, so
    the limit is 2 t_crit), nudged, comes to rest at m g / k_n at 1.9 t_crit and chatters
    at 2.1 t_crit."""
    law = LinearCoulomb(kn=KN, restitution=0.05, dashpot=dashpot)
    zeta = damping_ratio(0.05)
    m = 4 / 3 * math.pi * R50**3 * RHO
    t_crit = math.sqrt(m / KN) * (math.sqrt(1 + k**2 * zeta**2) - k * zeta)
    rest = R50 - m * 9.81 / KN
    p = ParticleState.spheres([[0, 0, rest]], R50, RHO, velocity=[[0, 0, 1e-4]],
                              rotation=False)
    sim = Simulation(p, law, planes=[Plane((0, 0, 0), (0, 0, 1))], backend=backend,
                     dt=over_critical * t_crit, allow_supercritical=True)
    assert sim.dt_critical == pytest.approx(t_crit, rel=1e-12)
    sim.run(until=At(step=400))
    offset = abs(sim.particles.position[0, 2] - rest)
    if stable:
        assert offset < 1e-9 * (R50 - rest)
    else:  # the nudge (2 % of the overlap) grows until the grain chatters on the wall
        assert offset > 0.2 * (R50 - rest)


@pytest.mark.parametrize("material", [
    # Chung & Ooi (2011) test 1: R = 10 mm, +-10 m/s
    dict(young=48e9, poisson=0.20, density=2800.0),  # glass
    dict(young=20e9, poisson=0.25, density=2500.0),  # limestone
])
def test_hertz_two_sphere_impact(backend, material):
    """Hertz: delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5), F_max = 4/3 E* sqrt(R*)
    delta_max^1.5, t_c = 2.9433 delta_max / v (elastic, e = 1)."""
    r, v = 0.010, 20.0
    law = HertzMindlin(young=material["young"], poisson=material["poisson"])
    p = two_grains(r, material["density"], gap=1e-6, v_rel=v)
    e_star = material["young"] / (2 * (1 - material["poisson"] ** 2))
    r_star, m_star = r / 2, p.mass[0] / 2
    d_max = (15 * m_star * v**2 / (16 * e_star * math.sqrt(r_star))) ** 0.4
    f_max = 4 / 3 * e_star * math.sqrt(r_star) * d_max**1.5
    t_c = 2.9433 * d_max / v
    sim = Simulation(p, law, gravity=(0, 0, 0), dt=t_c / 400, backend=backend)
    t, d, f, v_out = collide(sim, r, 3 * t_c)
    assert t == pytest.approx(t_c, rel=1e-2)
    assert d == pytest.approx(d_max, rel=1e-2)
    assert f == pytest.approx(f_max, rel=1e-2)
    assert v_out == pytest.approx(v, rel=2e-3)


def _grain_on_floor(backend, v0, mu, rotation=False, law_kwargs=None):
    law = LinearCoulomb(kn=KN, friction=mu, **(law_kwargs or {}))
    m = 4 / 3 * math.pi * R50**3 * RHO
    z0 = R50 - m * 9.81 / KN  # start at the static overlap: no normal bounce
    p = ParticleState.spheres([[0, 0, z0]], R50, RHO, velocity=[[v0, 0, 0]], rotation=rotation)
    return Simulation(p, law, planes=[Plane((0, 0, 0), (0, 0, 1))], safety=0.05, backend=backend)


def test_grain_slides_to_rest_at_mu_g(backend):
    """A non-rotating grain sliding on a plane decelerates at mu g and stops at
    t = v0 / (mu g), x = v0^2 / (2 mu g); the friction ledger takes the kinetic energy."""
    mu, v0, g = 0.35, 1.0, 9.81
    sim = _grain_on_floor(backend, v0, mu)
    times, vx = [], []
    while sim.time < 1.2 * v0 / (mu * g):
        sim.run(until=At(step=sim.step + 10))
        times.append(sim.time)
        vx.append(sim.particles.velocity[0, 0])
    times, vx = np.array(times), np.array(vx)
    sliding = vx > 0.1 * v0
    slope = np.polyfit(times[sliding], vx[sliding], 1)[0]
    assert -slope == pytest.approx(mu * g, rel=1e-2)
    t_stop = times[np.argmax(vx < 1e-3 * v0)]
    assert t_stop == pytest.approx(v0 / (mu * g), rel=1e-2)
    assert sim.particles.position[0, 0] == pytest.approx(v0**2 / (2 * mu * g), rel=1e-2)
    e_kin0 = 0.5 * sim.particles.mass[0] * v0**2
    assert sim.energy().friction == pytest.approx(e_kin0, rel=1e-2)
    assert abs(sim.energy().error) < 1e-3 * e_kin0


def test_static_friction_holds_on_a_tenfold_larger_sphere(backend):
    """A grain resting on a fixed sphere ten times its size, at an angle with
    tan(alpha) = mu / 3, stays put: no creep at a 10:1 size ratio (cf. Vyas et al. 2025).
    The tangential spring starts slack and overshoots to twice the static load, still
    below the Coulomb limit, so nothing may slip."""
    big_r, mu, alpha = 10 * R50, 0.35, math.atan(0.35 / 3)
    m = 4 / 3 * math.pi * R50**3 * RHO
    k_pair = 4 * 90e6 * R50 * big_r / (R50 + big_r)
    d0 = m * 9.81 * math.cos(alpha) / k_pair
    dist = big_r + R50 - d0
    x = [0.0, dist * math.sin(alpha)], [0.0, dist * math.cos(alpha)]
    p = ParticleState.spheres(np.array([[x[0][0], 0, x[1][0]], [x[0][1], 0, x[1][1]]]),
                              [big_r, R50], RHO, rotation=False)
    p.flags[0] |= FIXED
    sim = Simulation(p, LinearCoulomb(kn_over_d=90e6, friction=mu), safety=0.1, backend=backend)
    start = sim.particles.position[sim.particles.ids == 1][0].copy()
    sim.run(until=At(seconds=0.5))
    moved = np.linalg.norm(sim.particles.position[sim.particles.ids == 1][0] - start)
    # elastic tangential sag only: |F_t| / k_t, a few micrometres
    sag = m * 9.81 * math.sin(alpha) / (0.25 * k_pair)
    assert moved < 3 * sag
    assert sim.energy().friction == 0.0


def test_block_bounces_on_fixed_grain_elastically(backend):
    """Block-grain contact: k_n = 4 (Kn/D) R* with R* = rR/(r+R); an undamped head-on hit on
    a fixed grain returns the block at its speed, after pi sqrt(m/k_n)."""
    r, big_r, mass = R50, 0.45, 850.0
    p = ParticleState.spheres([[0, 0, 0]], r, RHO, rotation=False)
    p.flags[0] |= FIXED
    block = sphere_block(big_r, mass, position=(0, 0, r + big_r + 1e-4), velocity=(0, 0, -2.0))
    sim = Simulation(p, LinearCoulomb(kn_over_d=90e6), block=block, gravity=(0, 0, 0),
                     safety=0.05, backend=backend)
    k_n = 4 * 90e6 * r * big_r / (r + big_r)
    t_c = math.pi * math.sqrt(mass / k_n)
    peak = 0.0
    while sim.time < t_c + 1e-3:
        sim.run(until=At(step=sim.step + 1))
        peak = max(peak, sim.block.force[2])
    assert sim.block.velocity[2] == pytest.approx(2.0, rel=2e-3)
    assert peak == pytest.approx(2.0 * math.sqrt(mass * k_n), rel=1e-2)


def test_hertz_block_on_a_fixed_grain_uses_rigid_moduli(backend):
    """The block is a rigid partner: E* = E / (1 - nu^2). Its peak force on a fixed grain
    follows 1/2 M v^2 = 8/15 E* sqrt(R*) delta^2.5, F = 4/3 E* sqrt(R*) delta^1.5."""
    young, nu, v = 1e8, 0.3, 1.0
    law = HertzMindlin(young=young, poisson=nu)
    r, big_r, mass = R50, 0.45, 850.0
    p = ParticleState.spheres([[0, 0, 0]], r, RHO, rotation=False)
    p.flags[0] |= FIXED
    block = sphere_block(big_r, mass, position=(0, 0, r + big_r + 1e-5), velocity=(0, 0, -v))
    sim = Simulation(p, law, block=block, gravity=(0, 0, 0), safety=0.02, backend=backend)
    e_star, r_star = young / (1 - nu**2), r * big_r / (r + big_r)
    d_max = (0.5 * mass * v**2 * 15 / (8 * e_star * math.sqrt(r_star))) ** 0.4
    f_max = 4 / 3 * e_star * math.sqrt(r_star) * d_max**1.5
    peak = 0.0
    while sim.block.velocity[2] < 0 or sim.block.force[2] > 0:
        sim.run(until=At(step=sim.step + 1))
        peak = max(peak, sim.block.force[2])
    assert peak == pytest.approx(f_max, rel=1e-2)
    assert sim.block.velocity[2] == pytest.approx(v, rel=2e-3)


@pytest.mark.parametrize("loaded", [False, True])
@pytest.mark.parametrize("second_order", [False, True])
@pytest.mark.parametrize("delta", [1e-4, -1e-6])
def test_a_frictionless_slider_releases_its_spring_into_the_friction_ledger(loaded,
                                                                           second_order, delta):
    """At mu = 0 the slider slips at a cap of zero: no tangential force, no spring left.
    A spring loaded at an earlier friction (friction lowered) is released and its energy
    k_t s.s / 2, with the spring's work over the step, is friction; without a spring
    nothing is dissipated but by the normal dashpot. The Numba slider (which skips the
    tangential work when there is no spring to release) and its NumPy twin agree on every
    output, with both dashpots, in contact and within a step of it (``delta`` <= 0)."""
    from rockimpact.dem.laws.slider import (spring_dashpot_slider,
                                            spring_dashpot_slider_reference)

    kt, coef, ct, dt, u = 2.0e6, 40.0, 20.0, 1e-5, 0.2  # [N/m], [N s/m], [N s/m], [s], [m/s]
    f_el = 2.0e8 * max(delta, 0.0)  # [N]
    n, v = np.array([0.0, 0.0, 1.0]), np.array([0.3, -0.2, 0.1])  # [-], [m/s]
    s = np.array([1e-6, 2e-6, 0.0]) if loaded else np.zeros(3)  # [m], in the tangent plane
    t = v - v.dot(n) * n
    released = loaded and delta > 0
    expected = 0.5 * kt * s.dot(t) * dt + 0.5 * kt * s.dot(s) if released else 0.0
    fx, fy, fz, sx, sy, sz, e_fric, e_damp = spring_dashpot_slider(
        f_el, delta, u, kt, coef, 0.0, ct, 0.0, *n, *v, *s, dt, second_order)
    force, spring, e_fric_ref, e_damp_ref = spring_dashpot_slider_reference(
        np.array([f_el]), np.array([delta]), np.array([u]), np.array([kt]), np.array([coef]),
        0.0, np.array([ct]), 0.0, n[None], v[None], s[None], dt, second_order)
    np.testing.assert_allclose(force[0], force[0].dot(n) * n, rtol=0, atol=1e-12)  # normal
    np.testing.assert_allclose((fx, fy, fz), force[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(np.abs([sx, sy, sz]), 0.0)
    np.testing.assert_array_equal(np.abs(spring[0]), 0.0)
    for e in (e_fric, e_fric_ref):
        assert e == pytest.approx(expected, rel=1e-12, abs=1e-300)
    assert e_damp == pytest.approx(e_damp_ref, rel=1e-12, abs=1e-300)
    assert (e_damp != 0.0) == (delta > 0 or second_order)  # the normal dashpot worked
