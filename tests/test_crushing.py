"""Crushable grains: the tests T1-T13 of ../shared/reference/crushing.md (section 9) that
need no calibrated parameters: the split tables' geometry, what a split keeps (mass,
momentum, energy), the trigger at the analytic force, the size effect, the strengths'
statistics, and a bed crushed by a block (mass ledger, energy ledger, comminution limit,
capacity, the time-step guard, determinism, unbreakable grains)."""

import math

import numpy as np
import pytest
from scipy import stats

from helpers import SMALL_SCENE
from rockimpact import Simulation
from rockimpact.dem.crushing import (
    SPLITS, Breakage, CapacityError, GrainStrength, check_split_table, fragments, limit_force,
    random_rotation, retained_fraction, split_table,
)
from rockimpact.dem.checks import critical_time_step
from rockimpact.dem.laws import HertzMindlin
from rockimpact.dem.walls import Plane, box_planes
from rockimpact.errors import ParameterError
from rockimpact.parallel import at_most
from rockimpact.roles import Recorder
from rockimpact.state import FIXED, BlockState, ParticleState
from rockimpact.triggers import When

E, NU = 25e9, 0.25  #: the grains' Young's modulus [Pa] and Poisson's ratio [-]
KEPT = {"hexlet-14": 2341 / 4500, "tetra-14": 0.512864}  #: crushing.md 4.2, 4.3


# ---------------------------------------------------------------- T1: the split tables
@pytest.mark.parametrize("name", sorted(SPLITS))
def test_split_tables_are_inscribed_disjoint_and_centred(name):
    t = split_table(name)
    c, rho = t[:, :3], t[:, 3]
    assert t.shape == (14, 4)
    assert (np.linalg.norm(c, axis=1) + rho).max() <= 1.0 + 1e-12
    gap = np.linalg.norm(c[:, None] - c[None], axis=2) - (rho[:, None] + rho[None])
    np.fill_diagonal(gap, np.inf)
    assert gap.min() >= -1e-12
    assert retained_fraction(t) == pytest.approx(KEPT[name], abs=1e-6)
    assert np.abs((rho[:, None] ** 3 * c).sum(axis=0)).max() < 1e-12
    # every fragment touches the parent's surface (the densest inscribed set of its kind)
    assert np.allclose(np.linalg.norm(c, axis=1) + rho, 1.0, atol=1e-12)


def test_a_table_that_leaves_the_parent_or_overlaps_is_refused():
    t = split_table("hexlet-14")
    out = t.copy()
    out[0, 2] = 0.6  # reaches 1.1 parent radii
    with pytest.raises(ParameterError, match="inscribed"):
        check_split_table(out)
    with pytest.raises(ParameterError, match="overlap"):
        check_split_table(np.array([[0.25, 0, 0, 0.5], [-0.25, 0, 0, 0.5]]))
    with pytest.raises(ParameterError, match="must be one of"):
        split_table("hexlet-13")


# ---------------------------------------------------------------- T3, T4: what a split keeps
@pytest.mark.parametrize("name", sorted(SPLITS))
def test_a_split_keeps_the_momentum_of_its_mass_and_never_adds_kinetic_energy(name):
    rng = np.random.default_rng(4)
    t = split_table(name)
    for _ in range(50):
        R, v, w = 0.05, rng.normal(size=3), rng.normal(size=3) * 40.0
        x, r, u = fragments(t, np.zeros(3), R, v, w, random_rotation(rng), shrink=0.0)
        m = r**3  # density and 4/3 pi cancel: the parent's mass is R^3
        assert np.allclose((m[:, None] * u).sum(axis=0), KEPT[name] * R**3 * v, rtol=1e-12)
        kin_parent, rot_parent = 0.5 * R**3 * v @ v, 0.5 * 0.4 * R**5 * w @ w
        kin = 0.5 * np.sum(m * np.sum(u**2, axis=1)) + 0.5 * np.sum(0.4 * m * r**2) * (w @ w)
        # translation keeps sum rho^3 exactly; the spin at most the cloud's inertia / 0.4
        assert kin <= kin_parent + rot_parent
        assert kin - KEPT[name] * kin_parent <= 0.42 * rot_parent + 1e-12 * kin


@pytest.mark.parametrize("name", sorted(SPLITS))
def test_a_split_raises_no_contact_overlap_or_elastic_energy(name):
    """T5: random parents among 1-8 neighbours (0.3-3 R, overlaps up to 5 % of R): each
    neighbour's overlap with a fragment is at most its overlap with the parent, and the
    Hertz energy sum sqrt(R*) delta^2.5 never grows (crushing.md found at most 0.763 and
    0.793 of it)."""
    rng = np.random.default_rng(11)
    t = split_table(name)
    worst = 0.0
    for _ in range(3000):
        k = rng.integers(1, 9)
        rj = rng.uniform(0.3, 3.0, k)
        overlap = rng.uniform(0.0, 0.05, k)
        normal = rng.normal(size=(k, 3))
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        xj = normal * (1.0 + rj - overlap)[:, None]
        x, r, _ = fragments(t, np.zeros(3), 1.0, np.zeros(3), np.zeros(3),
                            random_rotation(rng), shrink=0.0)
        d_after = r[:, None] + rj[None] - np.linalg.norm(x[:, None] - xj[None], axis=2)
        assert (d_after <= overlap[None] + 1e-12).all()
        u_before = np.sum(np.sqrt(rj / (1 + rj)) * overlap**2.5)
        pos = np.maximum(d_after, 0.0)
        u_after = np.sum(np.sqrt(r[:, None] * rj / (r[:, None] + rj)) * pos**2.5)
        assert u_after <= u_before * (1 + 1e-9)
        worst = max(worst, u_after / u_before)
    assert worst < 0.85


# ---------------------------------------------------------------- T6: the trigger
class _LowerContactOverlap(Recorder):
    """The overlap of the grain with what lies under it (the floor z = 0, or the grain of
    prescribed motion below) at each step's end [m]."""

    def __init__(self, below):
        self.below, self.steps, self.overlap = below, [], []

    def record(self, snap):
        p = snap.particles
        i = int(np.flatnonzero(p.flags & FIXED == 0)[0])
        if self.below is None:
            overlap = p.radius[i] - p.position[i, 2]
        else:
            j = int(np.flatnonzero(p.ids == self.below)[0])
            overlap = p.radius[i] + p.radius[j] - np.linalg.norm(p.position[i] - p.position[j])
        self.steps.append(snap.step)
        self.overlap.append(float(overlap))


def _press(backend, below, sigma=2e9, r=0.05, speed=0.2):
    """A grain of radius ``r`` on the floor z = 0 (``below`` = "floor") or on a fixed grain
    of its size (``below`` = "grain"), under a platen grain of prescribed motion pressing down
    at ``speed`` [m/s]. On the floor the platen is of radius 2r, so that the floor's contact
    (the rigid E*) reaches F_lim first; between two grains of radius r both contacts reach it
    together. Returns the breakage, the lower contact's overlaps and the step."""
    law = HertzMindlin(young=E, poisson=NU, friction=0.3, restitution=0.3)
    if below == "floor":
        p = ParticleState.spheres([(0, 0, r), (0, 0, 4 * r + 1e-4)], [r, 2 * r], 2650.0,
                                  rotation=False)
        planes, lower = [Plane((0, 0, 0), (0, 0, 1))], None
    else:
        p = ParticleState.spheres([(0, 0, 3 * r), (0, 0, 5 * r + 1e-4), (0, 0, r)], r,
                                  2650.0, rotation=False)
        p.flags[2] |= FIXED
        planes, lower = [], 2
    p.flags[1] |= FIXED
    p.velocity[1] = (0, 0, -speed)
    brk = Breakage(GrainStrength(sigma, 0.1, size_exp=0.0, variability=0.0), 0.01,
                   capacity=30, seed=3)
    rec = _LowerContactOverlap(lower)
    sim = Simulation(p, law, planes=planes, gravity=(0, 0, 0), safety=0.2, operations=[brk],
                     recorders=[rec], backend=backend)
    dt = sim.dt
    sim.run(until=When(lambda s: len(brk.log) > 0), max_steps=20000)
    return brk, rec, dt


@pytest.mark.parametrize("below", ["floor", "grain"])
def test_a_grain_between_platens_breaks_at_the_analytic_force(backend, below):
    """F_lim = pi^3 sigma^3 (3 R* / (4 E*))^2, reached at the overlap R* (3 pi sigma /
    (4 E*))^2 (crushing.md 3.1): on a rigid floor R* = r and E* = E / (1 - nu^2); on an
    equal grain R* = r/2 and E* = E / (2 (1 - nu^2)), the same F_lim. The grain breaks at the
    first step whose state reaches it, not one step later."""
    sigma, r, speed = 2e9, 0.05, 0.2
    brk, rec, dt = _press(backend, below, sigma, r, speed)
    assert len(brk.log) == 1 and brk.log.diameter[0] == pytest.approx(2 * r)
    rigid = E / (1 - NU**2)
    r_eff, e_star = (r, rigid) if below == "floor" else (r / 2, rigid / 2)
    delta_lim = r_eff * (3 * math.pi * sigma / (4 * e_star)) ** 2
    f_lim = math.pi**3 * sigma**3 * (3 * r / (4 * rigid)) ** 2  # the floor's, in both
    assert limit_force(sigma, r_eff, e_star) == pytest.approx(f_lim, rel=1e-12)
    k = rec.steps.index(brk.log.step[0])  # the state the break was decided on
    assert rec.overlap[k] >= delta_lim > rec.overlap[k - 1]
    increment = speed * dt  # the platen's travel in a step
    assert rec.overlap[k] - delta_lim <= increment
    force = 4 / 3 * e_star * math.sqrt(r_eff) * rec.overlap[k] ** 1.5
    assert force == pytest.approx(f_lim, rel=1.5 * increment / delta_lim)


# ---------------------------------------------------------------- T7, T8: strengths
def test_the_limit_force_scales_as_d_to_the_two_minus_three_size_exp():
    e_star = E / (1 - NU**2)
    d = np.geomspace(1e-3, 1e-1, 9)
    for size_exp in (0.1, 0.3, 0.9):
        s = GrainStrength(2e9, 0.01, size_exp=size_exp, variability=0.0)
        f = limit_force(s.mean(d), d / 2, e_star)
        slope = np.polyfit(np.log(d), np.log(f), 1)[0]
        assert slope == pytest.approx(2 - 3 * size_exp, abs=1e-6)


def test_normal_strengths_have_the_mean_and_scatter_asked_for():
    s = GrainStrength(2e9, 0.01, size_exp=0.3, variability=0.2)
    n = 4000
    sigma = s.draw(np.full(n, 0.02), np.random.default_rng(8))
    mean = s.mean(0.02)
    assert abs(sigma.mean() / mean - 1) < 3 * 0.2 / math.sqrt(n)
    assert abs(sigma.std(ddof=1) / sigma.mean() - 0.2) < 3 * 0.2 / math.sqrt(2 * n)
    assert stats.kstest(sigma / mean, stats.norm(1.0, 0.2).cdf).pvalue > 0.01


def test_weibull_strengths_give_single_grain_strengths_of_a_third_of_the_modulus():
    """sigma_lim Weibull of modulus M: F_lim/d^2 ~ sigma_lim^3 is Weibull of modulus M/3."""
    M, n, d = 9.0, 4000, 0.02
    s = GrainStrength(2e9, 0.01, size_exp=0.3, weibull_modulus=M)
    sigma = s.draw(np.full(n, d), np.random.default_rng(9))
    assert abs(sigma.mean() / s.mean(d) - 1) < 3 * sigma.std() / s.mean(d) / math.sqrt(n)
    f = limit_force(sigma, d / 2, E / (1 - NU**2)) / d**2
    shape, _, _ = stats.weibull_min.fit(f, floc=0.0)
    assert shape == pytest.approx(M / 3, rel=0.05)
    assert stats.kstest(f, stats.weibull_min(shape, scale=np.quantile(f, 1 - math.exp(-1))).cdf
                        ).pvalue > 0.01


def test_strength_inputs_are_checked():
    with pytest.raises(ParameterError, match="sigma_lim0"):
        GrainStrength(-1.0, 0.01)
    with pytest.raises(ParameterError, match="d0"):
        GrainStrength(1e9, 0.0)
    with pytest.raises(ParameterError, match="comminution_limit"):
        Breakage(GrainStrength(1e9, 0.01), -0.01)


# ---------------------------------------------------------------- a bed under a block
def _bed(backend, sigma=1.2e9, d_lim=0.03, capacity=None, seed=5, speed=4.0, t_end=0.01,
         crushable=True, preset_step=False, sideways=0.0, farfield=None):
    """48 grains (r = 0.0425-0.05 m) on a 4 x 4 x 3 lattice in a box, hit by a 60 kg block
    of R = 0.15 m at ``speed`` [m/s] down (and ``sideways``, half of it across [m/s]); no
    dashpots (the ledger closes with friction alone)."""
    rng = np.random.default_rng(2)
    r = 0.05
    g = np.arange(4) * 2.02 * r + 1.01 * r
    pos = np.array([(x, y, z) for x in g for y in g for z in g[:3]])
    p = ParticleState.spheres(pos, r * (1 - 0.15 * rng.random(len(pos))), 2650.0)
    law = HertzMindlin(young=E, poisson=NU, friction=0.3)
    side = 8.08 * r
    block = BlockState(position=(side / 2, side / 2, 6.2 * r + 0.151),
                       velocity=(sideways, 0.5 * sideways, -speed),
                       radius=0.15, mass=60.0)
    brk = Breakage(GrainStrength(sigma, 0.1, size_exp=0.3, variability=0.3), d_lim,
                   capacity=capacity, seed=seed, safety=0.2 if preset_step else None)
    dt = None
    if preset_step:  # the step of the smallest fragment breakage can make
        dt = 0.2 * critical_time_step(law, brk.with_smallest_fragment(p), block=block)[0]
    mass0, n0 = float(p.mass.sum()), len(p)
    watch = _Watch(brk, mass0)
    sim = Simulation(p, law, planes=box_planes((0, 0, 0), (side, side, 2.0)), block=block,
                     dt=dt, safety=0.2, operations=[brk] if crushable else [],
                     recorders=[watch], backend=backend, farfield=farfield)
    if t_end is not None:
        sim.run(until=t_end)
    return sim, brk, mass0, n0, watch


class _Watch(Recorder):
    """At every step's end: the grains' and fines' mass against the initial mass [-], and the
    step just taken over the lightest grain's critical step (the grains it moved: a break
    at its start made them) [-]."""

    def __init__(self, breakage, mass0):
        self.breakage, self.mass0 = breakage, mass0
        self.mass_error, self.step_over_critical = [], []
        self.law = HertzMindlin(young=E, poisson=NU, friction=0.3)

    def record(self, snap):
        p = snap.particles
        self.mass_error.append(abs((p.mass.sum() + self.breakage.mass_lost) / self.mass0 - 1))
        light = int(np.argmin(p.mass))
        critical = self.law.critical_time_step(float(p.radius[light]), float(p.mass[light]))
        self.step_over_critical.append(snap.dt / critical)


@pytest.fixture(scope="module")
def crushed_bed():
    return {b: _bed(b) for b in ("numpy", "numba")}


def test_a_crushed_bed_keeps_its_mass_and_closes_its_ledger(crushed_bed, backend):
    """T2, T5, T10-T12: mass of the grains + fines = the initial mass at every step; 13 more
    grains a break; no grain below the comminution limit broke, nor a fragment in the step
    it was made; every step ran at most at its fraction of the critical step of the grains
    it moved; no breaking step released a negative energy; the ledger closes with
    breakage booked."""
    sim, brk, mass0, n0, watch = crushed_bed[backend]
    assert max(watch.mass_error) < 1e-12
    assert max(watch.step_over_critical) <= 0.2 * (1 + 1e-9)
    assert all(born < step for born, step in zip(brk.log.born, brk.log.step))
    assert any(born >= 0 for born in brk.log.born)  # fragments broke again
    scale = max(abs(e) for _, e in brk.releases)
    assert min(e for _, e in brk.releases) >= -1e-9 * scale
    breaks = len(brk.log)
    assert breaks >= 3
    assert len(sim.particles) == n0 + 13 * breaks
    assert (sim.particles.mass.sum() + brk.mass_lost) / mass0 - 1 == pytest.approx(0, abs=1e-12)
    assert sum(brk.log.mass_lost) == pytest.approx(brk.mass_lost, rel=1e-12)
    assert min(brk.log.diameter) >= brk.comminution_limit
    assert all(ratio >= 1.0 for ratio in brk.log.ratio)
    assert sim.dt <= 0.2 * sim.dt_critical * (1 + 1e-9)
    assert brk.dt_lowered >= 1
    e = sim.energy()
    assert e.breakage == pytest.approx(brk.energy, rel=1e-12)
    # what the splits released (beyond the fines' share of the parents' motion and weight)
    # is elastic energy and spin: never negative
    assert brk.energy - brk.fines_energy >= 0.0
    block_energy = 0.5 * 60.0 * 4.0**2
    assert abs(e.error) < 2e-3 * block_energy


def test_a_step_set_for_the_smallest_fragment_is_never_lowered():
    """T12, the other way: a run whose step is set at the start from the smallest fragment
    breakage can make (a far field's fixed step) keeps it through every break."""
    sim, brk, _, _, _ = _bed("numba", preset_step=True, t_end=0.006)
    assert len(brk.log) >= 2 and brk.dt_lowered == 0
    r_min = float(sim.particles.radius.min())
    assert r_min >= 0.2 * brk.comminution_limit / 2 * (1 - 1e-6)
    assert sim.dt <= 0.2 * sim.dt_critical * (1 + 1e-9)


def test_a_far_field_refuses_a_break_that_would_lower_its_step_before_any_change():
    """With a far field (one step for its integrator), fragments that would lower the step
    stop the run with TimeStepError, and the grains are those before the break."""
    from rockimpact.errors import TimeStepError
    from rockimpact.farfield import build_far_field_mesh
    from rockimpact.farfield.rigid import RigidFarField

    far = RigidFarField(build_far_field_mesh(1.0, 1.0, 0.5, thickness=0.5))
    sim, brk, _, n0, _ = _bed("numba", farfield=far, t_end=None)
    with pytest.raises(TimeStepError, match="no grain was broken") as caught:
        sim.run(until=0.01)
    assert "Breakage.with_smallest_fragment" in str(caught.value)
    assert len(brk.log) == 0 and len(sim.particles) == n0 and sim.energy().breakage == 0
    sim, brk, _, n0, _ = _bed("numba", farfield=far, preset_step=True, t_end=0.006)
    assert len(brk.log) >= 2 and len(sim.particles) == n0 + 13 * len(brk.log)


def test_the_two_backends_break_the_same_grains(crushed_bed):
    (_, a, _, _, _), (_, b, _, _, _) = crushed_bed["numpy"], crushed_bed["numba"]
    assert a.log.parent == b.log.parent and a.log.step == b.log.step
    assert a.log.ratio == pytest.approx(b.log.ratio, rel=1e-9)


def test_breakage_is_the_same_on_any_number_of_threads():
    """T13: one and two Numba threads give the same breakage log and the same grains."""
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs two Numba threads (NUMBA_NUM_THREADS)")
    runs = []
    for threads in (1, 2):
        with at_most(threads):
            assert numba.get_num_threads() == threads
            sim, brk, _, _, _ = _bed("numba", t_end=0.006)
        order = np.argsort(sim.particles.ids)
        runs.append((brk.log.parent, brk.log.step, sim.particles.position[order]))
    assert runs[0][0] == runs[1][0] and runs[0][1] == runs[1][1]
    assert np.array_equal(runs[0][2], runs[1][2])


def test_unbreakable_grains_run_bit_for_bit_as_without_breakage():
    """T11: sigma_lim,0 = inf, or a comminution limit above every grain, changes nothing."""
    plain, _, _, _, _ = _bed("numba", t_end=0.004, crushable=False)
    for kwargs in ({"sigma": math.inf}, {"d_lim": 1.0}):
        sim, brk, _, _, _ = _bed("numba", t_end=0.004, **kwargs)
        assert len(brk.log) == 0 and sim.step == plain.step
        assert np.array_equal(sim.particles.position, plain.particles.position)
        assert np.array_equal(sim.particles.velocity, plain.particles.velocity)


def test_a_break_beyond_the_capacity_is_refused_by_name():
    with pytest.raises(CapacityError, match="capacity of 50"):
        _bed("numpy", capacity=50)


def test_breakage_needs_a_hertzian_law():
    from rockimpact.dem.laws import LinearCoulomb

    p = ParticleState.spheres([(0, 0, 0.05)], 0.05, 2650.0)
    sim = Simulation(p, LinearCoulomb(kn_over_d=9e7), planes=[Plane((0, 0, 0), (0, 0, 1))],
                     operations=[Breakage(GrainStrength(1e9, 0.1), 0.01)])
    with pytest.raises(ParameterError, match="Hertzian"):
        sim.run(until=When(lambda s: True))


def _scaled_bed(alpha, t_end=0.006):
    """The bed of :func:`_bed` with every length scaled by ``alpha`` (grains, box, block,
    d0, d_lim), masses by alpha^3 and time by alpha, without gravity (its rho g z would
    not scale): velocities and stresses are the same at every alpha."""
    rng = np.random.default_rng(2)
    r = 0.05 * alpha
    g = np.arange(4) * 2.02 * r + 1.01 * r
    pos = np.array([(x, y, z) for x in g for y in g for z in g[:3]])
    p = ParticleState.spheres(pos, r * (1 - 0.15 * rng.random(len(pos))), 2650.0)
    side = 8.08 * r
    block = BlockState(position=(side / 2, side / 2, 6.2 * r + 0.151 * alpha),
                       velocity=(0, 0, -4.0), radius=0.15 * alpha, mass=60.0 * alpha**3)
    brk = Breakage(GrainStrength(1.2e9, 0.1 * alpha, size_exp=0.3, variability=0.3),
                   0.03 * alpha, seed=5)
    sim = Simulation(p, HertzMindlin(young=E, poisson=NU, friction=0.3),
                     planes=box_planes((0, 0, 0), (side, side, 2.0 * alpha)), block=block,
                     gravity=(0, 0, 0), safety=0.2, operations=[brk], backend="numba")
    sim.run(until=t_end * alpha)
    return sim, brk


def test_breakage_is_the_same_when_every_length_is_scaled_by_250():
    """T9: the criterion is a stress. The bed and a copy 250 times larger (the paper's
    upscaling of Fontainebleau sand), with time scaled alike, break the same grains at the
    same steps, and their grains end at the same places over alpha, to round-off."""
    (a, log_a), (b, log_b) = _scaled_bed(1.0), _scaled_bed(250.0)
    assert len(log_a.log) >= 2
    assert log_b.log.parent == log_a.log.parent and log_b.log.step == log_a.log.step
    assert np.allclose(log_b.log.ratio, log_a.log.ratio, rtol=1e-8)
    assert np.allclose(np.array(log_b.log.diameter) / 250.0, log_a.log.diameter, rtol=1e-12)
    ia, ib = np.argsort(a.particles.ids), np.argsort(b.particles.ids)
    assert np.allclose(b.particles.position[ib] / 250.0, a.particles.position[ia], rtol=0,
                       atol=1e-9)
    assert np.allclose(b.particles.velocity[ib], a.particles.velocity[ia], rtol=0, atol=1e-6)
    assert b.dt / a.dt == pytest.approx(250.0, rel=1e-12)


def test_the_criterion_kernels_agree_with_their_twins_and_with_brute_force():
    """Each grain's (sigma_F / sigma_lim)^2 over its contacts with grains, planes, the block
    and a facet wall: the Numba kernels, their NumPy twins, and a double loop agree."""
    from rockimpact import FacetWall
    from rockimpact.dem.kernels import crushing as fast
    from rockimpact.dem.reference import crushing as spec

    rng = np.random.default_rng(12)
    n = 300
    pos = rng.random((n, 3)) * (0.4, 0.4, 0.25)
    p = ParticleState.spheres(pos, 0.02 + 0.01 * rng.random(n), 2650.0)
    wall = FacetWall.rectangle((0, 0, 0), (0.4, 0, 0), (0, 0.4, 0), 3, 3)
    block = BlockState(position=(0.2, 0.2, 0.41), velocity=(0, 0, 0), radius=0.15, mass=50.0)
    sim = Simulation(p, HertzMindlin(young=E, poisson=NU), block=block, facet_walls=[wall],
                     planes=[Plane((0, 0, 0.25), (0, 0, -1)), Plane((0, 0, 0), (1, 0, 0))],
                     max_initial_overlap=3.0, backend="numpy")
    p, c = sim.particles, sim.contacts
    thr_grain, thr_rigid = rng.uniform(0.5, 2.0, n) * 1e-3, rng.uniform(0.5, 2.0, n) * 4e-3
    out = []
    for k in (fast, spec):
        ratio = np.zeros(n)
        k.pair_stress_ratio(p.position, p.radius, c.offsets, c.partners, c.active,
                            c.t_offsets, c.t_pairs, thr_grain, ratio)
        pairs_only = ratio.copy()
        k.plane_stress_ratio(p.position, p.radius, sim.forces._plane_point,
                             sim.forces._plane_normal, thr_rigid, ratio)
        k.sphere_stress_ratio(p.position, p.radius, c.block_grains, block.position,
                              block.radius, thr_rigid, ratio)
        fc = c.facets[0]
        k.facet_stress_ratio(p.position, p.radius, fc.grain, fc.facet, wall.vertices,
                             wall.triangles, thr_rigid, ratio)
        out.append((pairs_only, ratio))
    assert np.array_equal(out[0][0] > 0, out[1][0] > 0)
    assert np.allclose(out[0][0], out[1][0], rtol=1e-12, atol=0)
    assert np.allclose(out[0][1], out[1][1], rtol=1e-12, atol=0)
    brute = np.zeros(n)
    for i in range(n):
        for j in range(n):
            d = p.radius[i] + p.radius[j] - np.linalg.norm(p.position[i] - p.position[j])
            if i != j and d > 0:
                r_eff = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j])
                brute[i] = max(brute[i], d / r_eff / thr_grain[i])
    assert (brute > 0).sum() > n // 3
    assert np.allclose(out[1][0], brute, rtol=1e-12, atol=0)
    # the walls and the block raised some grains' loading above their pairs'
    assert (out[1][1] > out[1][0] * (1 + 1e-9)).sum() > 10


# ---------------------------------------------------------------- the crushable impact
#: The small impact scene (tests/helpers.py) from 4 m straight down, on Hertzian grains of
#: G = 1 GPa (so that they pluviate in seconds) that break at 0.2 GPa
CRUSHABLE = {"height": 4.0, "theta0": 0.0, "contact": "hertz", "grain_shear_modulus": 1e9,
             "crushable": 1, "sigma_lim0": 0.2e9, "strength_d0": 0.09,
             "comminution_limit": 0.04}


def test_crushable_grains_soften_the_impact_and_report_their_breaks(stratum_cache,
                                                                     monkeypatch):
    """A 60 kg block from 4 m on 1,000 Hertzian grains (G = 1 GPa) that break at 0.2 GPa,
    against the same packing unbreakable: the crushed stratum decelerates the block less
    and lets it in further (the trend of the paper's Fig. 15); the report counts the
    breaks, the fines and the grading (nowhere coarser after, finer somewhere), the grains
    gained 13 a break, and the coupled ledger closes with the breakage booked. (At 0.4 GPa
    four to seven grains broke, and whether they softened the impact depended on the
    packing, which differs from machine to machine: a_z,peak 0.89-1.00 of the unbreakable
    one's over seeds 1-3 here; at 0.2 GPa 41-60 broke, a_z,peak 0.48-0.52 of it, u_z,max
    2.5-3.4 times.)"""
    import tomllib

    from rockimpact.scenes import impact as im

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    data = {**tomllib.loads(SMALL_SCENE), **CRUSHABLE}
    runs = {c: im.run(im.ImpactScene.from_dict({**data, "crushable": c})) for c in (1, 0)}
    crushed, rigid = runs[1], runs[0]
    b = crushed.report["breakage"]
    assert b["breaks"] >= 3 and "breakage" not in rigid.report
    assert crushed.report["n_grains"] == rigid.report["n_grains"] + 13 * b["breaks"]
    assert b["dt_lowered"] == 0 and 0 < b["fines_fraction"] < 0.05
    assert b["d50_after"] < b["d50_before"] and b["d10_after"] < b["d10_before"]
    curves = crushed.tables["grading"]  # crushing only makes the stratum finer
    assert np.all(curves["passing_after"] >= curves["passing_before"] - 1e-12)
    assert np.any(curves["passing_after"] > curves["passing_before"] + 1e-6)
    assert curves["passing_before"][-1] == pytest.approx(1.0)
    assert "grading" not in rigid.tables
    assert crushed.report["energy"]["breakage"] == pytest.approx(b["breakage_energy"])
    assert abs(crushed.summary.energy_error) < 0.02
    assert crushed.summary.a_z_peak_g < 0.95 * rigid.summary.a_z_peak_g
    assert crushed.summary.u_z_max > 1.1 * rigid.summary.u_z_max
    with pytest.raises(ParameterError, match="needs contact = 'hertz'"):
        im.ImpactScene.from_dict({**data, "contact": "linear"})


def _histories(sim):
    """Every tangential history by grain ids: pairs {(id, id): s}, planes {id: s}, block."""
    p, c = sim.particles, sim.contacts
    ids = p.ids
    rows = c.pair_rows()
    pairs = {tuple(sorted((int(ids[i]), int(ids[j])))): c.shear[k].copy()
             for k, (i, j) in enumerate(zip(rows, c.partners)) if np.any(c.shear[k])}
    planes = {int(ids[i]): c.plane_shear[i].copy() for i in range(len(p))
              if np.any(c.plane_shear[i])}
    block = {int(ids[g]): c.block_shear[k].copy() for k, g in enumerate(c.block_grains)
             if np.any(c.block_shear[k])}
    return pairs, planes, block


def test_replacing_grains_keeps_the_other_grains_histories(backend):
    """Simulation.replace_grains: the grains kept keep every spring (with each other, the
    planes and the block), those of the grains gone go, the new grains start without any;
    the buffers follow the new number of grains."""
    sim, _, _, _, _ = _bed(backend, t_end=0.006, crushable=False, sideways=2.0)
    before = _histories(sim)
    assert before[0] and before[2]  # springs on pairs and the block (the planes' may be none)
    p = sim.particles
    gone = int(p.ids[np.argmax(p.position[:, 2])])  # a grain under the block
    keep = p.ids != gone
    new = ParticleState.spheres([(0.2, 0.2, 1.5)], 0.03, 2650.0)
    new.ids[:] = 1000
    sim.replace_grains(keep, new)
    pairs, planes, block = _histories(sim)
    for kept, now in zip(before, (pairs, planes, block)):
        expect = {k: v for k, v in kept.items() if gone not in np.atleast_1d(k)}
        assert set(now) <= set(expect) and len(now) >= 0.9 * len(expect)
        for k, v in now.items():  # re-projected on the contact planes: round-off
            assert np.allclose(v, expect[k], rtol=1e-9, atol=1e-15)
    assert not any(1000 in k for k in pairs) and 1000 not in planes and 1000 not in block
    n = len(sim.particles)
    assert n == len(p) and sim.forces.ext_force.shape == (n, 3)
    assert sim.contacts.plane_shear.shape[0] == n
    sim.run(until=sim.time + 1e-4)  # and the run goes on
    assert np.isfinite(sim.particles.position).all()
