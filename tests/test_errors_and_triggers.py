"""Bad input is refused with the parameter, its value and its unit; non-finite runs stop."""

import numpy as np
import pytest

from rockimpact import (At, ElasticMaterial, Every, HertzMindlin, LinearCoulomb, NonFiniteError,
                        ParameterError, ParticleState, Simulation, TimeStepError, When,
                        sphere_block)
from rockimpact.roles import Operation


def test_negative_radius_and_mass_are_refused():
    with pytest.raises(ParameterError, match=r"radius must be positive.*-0\.01 \[m\]"):
        ParticleState.spheres([[0, 0, 0], [1, 0, 0]], [0.05, -0.01], 2690.0)
    p = ParticleState.spheres([[0, 0, 0]], 0.05, 2690.0)
    p.mass[0] = -1.0
    with pytest.raises(ParameterError, match=r"mass must be positive.*-1 \[kg\]"):
        p.validate()
    with pytest.raises(ParameterError, match=r"block mass.*\[kg\]"):
        sphere_block(0.45, 0.0, (0, 0, 0))


@pytest.mark.parametrize("nu", [0.5, -1.0, 0.7])
def test_poisson_ratio_outside_its_range_is_refused(nu):
    with pytest.raises(ParameterError, match=r"poisson must lie in \(-1.0, 0.5\)"):
        ElasticMaterial(100e6, nu, 1720.0)
    with pytest.raises(ParameterError, match=r"poisson"):
        HertzMindlin(young=70e9, poisson=nu)


def test_time_step_above_the_critical_one_is_refused():
    p = ParticleState.spheres([[0, 0, 0], [0.2, 0, 0]], 0.045, 2690.0)
    law = LinearCoulomb(kn=8.1e6)
    crit = law.critical_time_step(0.045, p.mass[0])
    with pytest.raises(TimeStepError, match=r"dt = .* s, which exceeds the critical time step"):
        Simulation(p, law, dt=1.01 * crit)
    assert Simulation(p, law, dt=0.99 * crit).dt == pytest.approx(0.99 * crit)


def test_overlapping_grains_at_start_are_refused():
    p = ParticleState.spheres([[0, 0, 0], [0.08, 0, 0]], 0.045, 2690.0)  # overlap 0.01 m
    with pytest.raises(ParameterError, match=r"grains 0 and 1 overlap by 0\.01 m = 0\.222"):
        Simulation(p, LinearCoulomb(kn=8.1e6))
    Simulation(p, LinearCoulomb(kn=8.1e6), max_initial_overlap=0.3)


def test_block_overlapping_grains_at_start_is_refused():
    p = ParticleState.spheres([[0, 0, 0]], 0.045, 2690.0)
    block = sphere_block(0.45, 850.0, position=(0, 0, 0.45))
    with pytest.raises(ParameterError, match=r"the block overlaps grain 0"):
        Simulation(p, LinearCoulomb(kn=8.1e6), block=block)


def test_bad_law_parameters_are_refused():
    with pytest.raises(ParameterError, match=r"exactly one of kn"):
        LinearCoulomb()
    with pytest.raises(ParameterError, match=r"kn_over_d must be positive.*\[Pa\]"):
        LinearCoulomb(kn_over_d=-5.0)
    with pytest.raises(ParameterError, match=r"restitution must lie in \[0.0, 1.0\], got 1.5"):
        LinearCoulomb(kn=1e6, restitution=1.5)


class _Poison(Operation):
    """Sets one grain's velocity to NaN at a given step."""

    def __init__(self, step):
        self.trigger = When(lambda sim: sim.step == step)

    def apply(self, sim):
        sim.particles.velocity[1, 2] = np.nan


def test_a_non_finite_value_stops_the_run_naming_step_grain_and_quantity(backend):
    p = ParticleState.spheres([[0, 0, 0.5], [0.3, 0, 0.5]], 0.045, 2690.0)
    sim = Simulation(p, LinearCoulomb(kn=8.1e6), operations=[_Poison(7)], backend=backend)
    with pytest.raises(NonFiniteError, match=r"step 8: velocity of grain 1 \(row \d\) is not finite"):
        sim.run(until=At(step=20))
    assert sim.step == 7


def test_triggers_combine():
    class Clock:
        step, time, dt = 0, 0.0, 0.1

    c = Clock()
    every3, at = Every(steps=3), At(seconds=0.5)
    both, either, neither = every3 & At(seconds=0.5), every3 | At(seconds=0.5), ~(every3 | At(seconds=0.5))
    fired = []
    for k in range(1, 10):
        c.step, c.time = k, k * 0.1
        fired.append((both(c), either(c), neither(c)))
    # At fires once, at the first step that reaches it (k = 5)
    assert [f[0] for f in fired] == [False] * 9
    assert [f[1] for f in fired] == [k % 3 == 0 or k == 5 for k in range(1, 10)]
    assert [f[2] for f in fired] == [not (k % 3 == 0 or k == 5) for k in range(1, 10)]
    at = At(seconds=0.3)
    c.time = 0.3
    assert at(c) and not at(c)
    at.reset()
    assert at(c)
    every = Every(seconds=0.25)
    hits = []
    for k in range(1, 11):
        c.step, c.time = k, k * 0.1
        if every(c):
            hits.append(k)
    assert hits == [3, 5, 8, 10]
    later, hits = Every(seconds=0.25, start=0.32), []  # from 0.32 s on: 0.57 s, 0.82 s
    for k in range(1, 11):
        c.step, c.time = k, k * 0.1
        if later(c):
            hits.append(k)
    assert hits == [6, 9] and repr(later) == "Every(seconds=0.25, start=0.32)"


def test_a_wall_clock_trigger_counts_wall_seconds_and_forgets_them_when_pickled(monkeypatch):
    """WallClock(s) fires each time s seconds of wall-clock time have passed since its
    first call or its last firing, whatever the simulated time; pickled and read back (in
    another process, whose clock means nothing to it) it counts anew from its next call."""
    import pickle
    import types

    from rockimpact import triggers

    now = [100.0]
    monkeypatch.setattr(triggers, "_time", types.SimpleNamespace(perf_counter=lambda: now[0]))
    wall, sim = triggers.WallClock(10.0), None
    fired = []
    for t in (100.0, 105.0, 109.9, 110.0, 115.0, 125.0, 126.0):
        now[0] = t
        fired.append(wall(sim))
    assert fired == [False, False, False, True, False, True, False]
    copy = pickle.loads(pickle.dumps(wall))
    now[0] = 1e6  # another process's clock
    assert not copy(sim)
    now[0] += 9.0
    assert not copy(sim)
    now[0] += 1.0
    assert copy(sim)
    with pytest.raises(ValueError, match=r"WallClock\(seconds=\) must be > 0, got 0 \[s\]"):
        triggers.WallClock(0.0)


def test_run_until_a_condition_and_recorders():
    """A grain falls from rest: run until it has fallen 0.1 m; free fall says
    t = sqrt(2 h / g)."""
    from rockimpact.roles import Recorder

    class Heights(Recorder):
        def __init__(self):
            self.trigger, self.z = Every(steps=10), []

        def record(self, snap):
            assert not snap.particles.position.flags.writeable
            self.z.append(snap.particles.position[0, 2])

    p = ParticleState.spheres([[0, 0, 1.0]], 0.045, 2690.0)
    rec = Heights()
    sim = Simulation(p, LinearCoulomb(kn=8.1e6), recorders=[rec], dt=1e-4)
    sim.run(until=When(lambda s: s.particles.position[0, 2] < 0.9) | At(seconds=1.0))
    assert sim.time == pytest.approx(np.sqrt(2 * 0.1 / 9.81), abs=1.01e-4)
    assert len(rec.z) == sim.step // 10


def test_grain_behind_a_plane_is_refused():
    from rockimpact import Plane

    p = ParticleState.spheres([[0, 0, -0.01]], 0.045, 2690.0)
    with pytest.raises(ParameterError, match=r"grain 0 starts behind plane 0"):
        Simulation(p, LinearCoulomb(kn=8.1e6), planes=[Plane((0, 0, 0), (0, 0, 1))])


def test_bad_skins_ids_and_gravity_are_refused():
    p = ParticleState.spheres([[0, 0, 0], [0.2, 0, 0]], 0.045, 2690.0)
    with pytest.raises(ParameterError, match=r"block_skin must be >= 2 skin"):
        Simulation(p, LinearCoulomb(kn=8.1e6), skin=0.01, block_skin=0.015)
    with pytest.raises(ParameterError, match=r"gravity must be a finite 3-vector"):
        Simulation(p, LinearCoulomb(kn=8.1e6), gravity=(0, np.nan, -9.81))
    p.ids[1] = 0
    with pytest.raises(ParameterError, match=r"ids must be unique"):
        Simulation(p, LinearCoulomb(kn=8.1e6))


def test_an_operation_can_change_the_law():
    """Raising friction from 0 to 0.35 mid-run (the paper's stage iv) takes effect: a grain
    sliding freely starts to decelerate at mu g."""
    from dataclasses import replace

    from rockimpact import Plane

    class RaiseFriction(Operation):
        trigger = At(seconds=0.02)

        def apply(self, sim):
            sim.law = replace(sim.law, friction=0.35)

    r = 0.045
    m = 4 / 3 * np.pi * r**3 * 2690.0
    p = ParticleState.spheres([[0, 0, r - m * 9.81 / 8.1e6]], r, 2690.0, velocity=[[1.0, 0, 0]],
                              rotation=False)
    sim = Simulation(p, LinearCoulomb(kn=8.1e6, friction=0.0), planes=[Plane((0, 0, 0), (0, 0, 1))],
                     operations=[RaiseFriction()], safety=0.05)
    sim.run(until=At(seconds=0.02))
    assert sim.particles.velocity[0, 0] == pytest.approx(1.0, abs=1e-6)
    sim.run(until=At(seconds=0.12))
    assert sim.particles.velocity[0, 0] == pytest.approx(1.0 - 0.35 * 9.81 * 0.1, rel=2e-2)
