"""Pluviation: grains rained into a box in layers under gravity, then settled.

The recipe (source paper Sect. 3.1: deposition with a low friction mu0 gives the dense
stratum; e_max/e_min from series of pluviations varying the fall height and mu0):

1. diameters are drawn by mass from the PSD for the box's volume at a dense guess of the
   solid fraction, plus 5 % (the surplus is trimmed at the end);
2. they wait, frozen, on a jittered lattice of layers above the box that descends at the
   speed of a fall from ``fall_height``, sqrt(2 g h_f) (a moving hopper: grains of
   prescribed motion); each grain is released, at that speed, when its bottom is half a
   grain above the deposit (the top of the grains slower than 30 % of the fall speed), so
   the rain is continuous and every grain lands as if it had fallen h_f; in a soft rain
   (3) the lattice's upper layers wait outside the simulation, which they enter a few
   layers at a time before their release (they touch nothing: only their work is saved);
3. deposition uses the grains' contact law with friction ``friction`` (mu0) and dashpots of
   restitution ``restitution`` (a numerical device of the deposition only, which the
   e_max/e_min calibration absorbs), while the grains rain at ``rain_stiffness`` of the
   law's stiffness (1 by default; a soft rain below it takes a step 1/sqrt of it times
   longer); the run ends when the mean kinetic energy per grain falls below
   ``ke_tolerance`` m_mean g D50 (the settling criterion) or fails after ``max_time``;
4. once every grain is released, a soft rain's contacts are stiffened to the law's own
   stiffness, doubling every 20 h t_c / d_min (:func:`doubling_time`), in steps of 50
   time steps (nearly quasi-static: stiffened at once, the shaken frictionless
   deposit lost coordination and K0 beyond the seed-to-seed spread); once the mean kinetic
   energy per grain is then below ``lock_level`` m_mean g D50 (the rain has landed), the
   friction is raised to ``lock_friction``: a frictionless deposit has no angle of repose,
   and the slow flow that flattens its surface took three quarters of the run; the void
   ratio and K0 inside are already set (tangential springs start from zero), as when the
   paper raises mu to 0.35 after deposition;
5. grains whose tops stand above the box height are removed.

The report gives the void ratio, porosity and density measured in a sphere at mid-height
away from the walls, K0 = sigma_h / sigma_v in the same sphere, the coordination number and
the settling time.
"""

from __future__ import annotations

import math
import sys
import time as _time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import constants
from ..dem.checks import critical_time_step
from ..dem.laws import HertzMindlin, LinearCoulomb
from ..dem.walls import box_planes
from ..errors import (ParameterError, RockImpactError, check_fraction, check_nonnegative,
                      check_positive)
from ..io.checkpoint import (Checkpoints, UnreadableCheckpoint, checkpointing,
                             drop_checkpointers, read_checkpoint, warn_if_not_bit_for_bit)
from ..io.packings import cache_key
from ..io.results import provenance
from ..measure.sphere import measure_sphere, row_squared_norms
from ..parallel import threading_report
from ..roles import Generator, Operation
from ..simulation import Simulation
from ..state import FIXED, ParticleState
from ..triggers import Every, When
from .psd import PSD, realised

G = constants.GRAVITY

#: How often a pluviation that keeps a checkpoint writes it [s of wall-clock time]: at most
#: this much work is lost when the process stops. The demo box's state (13.8k grains, 73k
#: pairs) is 11 MB, written in 0.03 s, so a 4 m cube's takes about a second of ten minutes
CHECKPOINT_EVERY = 600.0


class SettlingError(RockImpactError):
    """A packing did not settle within its time limit."""


@dataclass
class PluviationReport:
    """What a pluviation produced (SI units).

    Attributes: n_grains, void_ratio e [-], porosity [-], solid_fraction [-], density (dry
    bulk) [kg/m3], k0 = sigma_h/sigma_v [-], coordination [-], settling_time (simulated)
    [s], seconds (wall clock) [s], d10, d50, d60 (realised) [m], seed, steps (time steps of
    the deposition), lock_time (when the friction was raised) [s], stiff_time (when the
    contacts reached the law's stiffness after the soft rain) [s], resumed_at_step (the step
    of the checkpoint the deposition went on from, -1 for none; its seconds are the work of
    every session), earlier_sessions (the git commit and thread count of each earlier
    session whose checkpoint it went on from, in order, as "commit/threads" joined by
    ", "; "" for none: the packing is that of the uninterrupted run bit for bit only where
    they are this one's).
    """

    n_grains: int
    void_ratio: float
    porosity: float
    solid_fraction: float
    density: float
    k0: float
    coordination: float
    settling_time: float
    seconds: float
    d10: float
    d50: float
    d60: float
    seed: int
    steps: int = 0
    lock_time: float = float("nan")
    stiff_time: float = float("nan")
    resumed_at_step: int = -1
    earlier_sessions: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


class _Hopper(Operation):
    """The frozen lattice descends at the fall speed; each grain is released (its FIXED flag
    cleared, keeping the fall speed) when its bottom reaches a gap of half a grain above the
    deposit, so that every grain lands at about sqrt(2 g h_f) and the rain is continuous.

    Only the lattice's lowest layers are in the simulation: the grains above wait in a
    queue, outside the neighbour grid and the lists (they touch nothing), and enter it,
    still frozen, a few layers at a time before they are released (:meth:`hold_back`)."""

    def __init__(self, speed, gap, landed_speed, layer_height):
        self.trigger = Every(steps=10)
        self.speed, self.gap, self.landed_speed = speed, gap, landed_speed
        # a queued grain enters when its bottom is within `enter` of the release height,
        # and every grain within `batch` enters with it: a list rebuild every few layers
        self.enter, self.batch = 2.0 * layer_height, 5.0 * layer_height
        self.queue = None  # a ParticleState, at its positions at queue_time [s]
        self.queue_time = 0.0
        self.done = False

    def hold_back(self, sim) -> None:
        """Take the grains above the first batch out of ``sim`` into the queue (``sim`` was
        made with all of them, so that its step fits the lightest)."""
        p = sim.particles
        wait = p.position[:, 2] - p.radius > self.gap + self.batch
        self.queue = p.subset(np.flatnonzero(wait))
        self.queue_time = sim.time
        sim.replace_grains(~wait, p.subset(np.zeros(0, dtype=np.int64)))

    def queued(self) -> int:
        """How many grains wait in the queue [-]."""
        return 0 if self.queue is None else len(self.queue)

    def queued_bottoms(self, time: float) -> np.ndarray:
        """Heights of the queued grains' bottoms at ``time`` [m]."""
        q = self.queue
        return q.position[:, 2] - q.radius - self.speed * (time - self.queue_time)

    def release_height(self, particles) -> float:
        """Grains of the lattice whose bottom is below it are released [m]: half a grain
        above the landed grains' top."""
        p = particles
        landed = ((p.flags & FIXED) == 0) & (row_squared_norms(p.velocity) < self.landed_speed**2)
        top = float(np.max(p.position[landed, 2] + p.radius[landed])) if landed.any() else 0.0
        return top + self.gap

    def _admit(self, sim, release_height: float) -> None:
        """Queued grains in the simulation, if the lowest is within ``enter`` of
        ``release_height`` [m]: all those within ``batch`` of it, at their place now."""
        if not self.queued():
            return
        q = self.queue
        bottom = self.queued_bottoms(sim.time)
        if bottom.min() > release_height + self.enter:
            return
        come = bottom <= release_height + self.batch
        added = q.subset(np.flatnonzero(come))
        added.position[:, 2] -= self.speed * (sim.time - self.queue_time)
        self.queue = q.subset(np.flatnonzero(~come))
        sim.replace_grains(np.ones(len(sim.particles), dtype=bool), added)

    def apply(self, sim) -> None:
        p = sim.particles
        frozen = (p.flags & FIXED) != 0
        if not frozen.any() and not self.queued():
            self.done = True
            return
        height = self.release_height(p)
        self._admit(sim, height)
        p = sim.particles
        frozen = (p.flags & FIXED) != 0
        release = frozen & (p.position[:, 2] - p.radius <= height)
        p.flags[release] &= np.uint8(0xFF ^ FIXED)


class _WorkClock:
    """The wall-clock seconds a deposition has taken, over every session that went on from
    its checkpoints: pickled, it holds the seconds so far; read back, it counts on from
    then."""

    def __init__(self, earlier: float = 0.0):
        self.earlier, self.start = float(earlier), _time.perf_counter()

    def seconds(self) -> float:
        return self.earlier + _time.perf_counter() - self.start

    def __reduce__(self):
        return _WorkClock, (self.seconds(),)


def _session(attrs: dict | None = None) -> str:
    """"commit/threads" of the code that runs now, or of the one that wrote a checkpoint
    of ``attrs``."""
    if attrs is None:
        attrs = {**provenance(), **threading_report()}
    return f"{attrs.get('git_commit', '?')}/{attrs.get('threads', '?')}"


def _mean_kinetic_energy(particles) -> float:
    """The grains' mean translational kinetic energy [J] (what the lock and the settling
    criterion compare)."""
    p = particles
    return 0.5 * float(np.mean(p.mass * row_squared_norms(p.velocity)))


def doubling_time(height: float, law, particles) -> float:
    """How long the stiffening after the rain takes to double the contacts' stiffness [s]:
    20 h t_c / d_min, ``height`` h [m], t_c the ``law``'s critical step
    (:func:`~rockimpact.dem.checks.critical_time_step`) and d_min the smallest grain: 20 times
    the crossing of h at the speed d_min / t_c, the deposit's long waves must follow. An
    empirical rule, set for the linear law: the P waves of a linear stratum are slower
    (95 m/s at a quarter of the paper's stiffness against d_min / t_c = 221 m/s), so this is
    about 9 of their crossings (0.14 s on the demo's box). A frictionless column of 20
    grains stiffened from a quarter took a kinetic energy of 1.1 % of the elastic energy
    it held at this rate, 3.2 % at twice it and 10 % at four times (tests/test_strata.py).
    Not measured for Hertz-Mindlin grains, whose d_min / t_c is higher against their P
    waves (the stiffening relatively faster)."""
    t_c, _ = critical_time_step(law, particles)
    return 20.0 * height * t_c / (2.0 * float(particles.radius.min()))


class _Lock(Operation):
    """Once the hopper is empty: stiffen the contacts from the fraction ``stiffness`` of the
    law's own stiffness to all of it (``law_at(s)``: the law at the fraction s), doubling
    it every ``doubling_time`` [s] (:func:`doubling_time`) in steps of :attr:`EVERY` time
    steps, so that the packing takes its new overlaps nearly quasi-statically; then, once
    the mean kinetic energy per grain is below ``level`` [J], raise the friction to
    ``friction`` (never lower it)."""

    EVERY = 50  #: steps between two applications

    def __init__(self, hopper, level, friction, law_at, stiffness, safety, doubling_time):
        # stiffness: the contacts' now, a fraction of the law's [-]; safety: of the step [-]
        self.trigger = Every(steps=self.EVERY)
        self.hopper, self.level, self.friction = hopper, level, friction
        self.law_at, self.stiffness, self.safety = law_at, stiffness, safety
        self.doubling_time = doubling_time
        self.time = None
        self.stiff_time = None  # when the contacts reached the law's stiffness [s]

    def apply(self, sim) -> None:
        if self.time is not None or not self.hopper.done:
            return
        p = sim.particles
        if self.stiffness < 1.0:
            self.stiffness = min(1.0, self.stiffness
                                 * 2.0 ** (self.EVERY * sim.dt / self.doubling_time))
            law = self.law_at(self.stiffness).replace(friction=sim.law.friction)
            # the step first: the law refuses a step above its critical one
            sim.dt = self.safety * critical_time_step(law, p)[0]
            sim.law = law
            return
        if self.stiff_time is None:
            self.stiff_time = sim.time
        if _mean_kinetic_energy(p) < self.level:
            sim.law = sim.law.replace(friction=max(self.friction, sim.law.friction))
            self.time = sim.time


@dataclass
class Pluviation(Generator):
    """Rain grains of ``psd`` into a box of ``size`` = (lx, ly, height) [m].

    Parameters
    ----------
    psd : PSD
    size : tuple of 3 floats
        Box width, length and stratum height [m].
    friction : float
        mu0 during deposition [-] (the paper: very low, for a dense stratum).
    fall_height : float
        Free fall of each layer onto the deposit [m].
    kn_over_d : float
        K_n/D of the linear law [Pa] (the paper: 90e6).
    kt_ratio : float
        k_t/k_n [-].
    restitution : float
        Restitution of the deposition dashpots [-].
    rotation : bool
        Whether grains may rotate.
    density : float
        Solid density rho_s [kg/m3].
    ke_tolerance : float
        Settled when the mean kinetic energy per grain < ke_tolerance m_mean g D50 [-].
    max_time : float
        Longest simulated deposition [s].
    safety : float
        Time step as a fraction of the critical one [-] (a dense bed breaks between 1.0 and
        1.1, ``benchmarks/dem_stability.py``). 0.7 makes strata that fall within the
        seed-to-seed spread of those made at 0.35, the default until algorithm 2, in half
        the steps (docs/strata.rst).
    skin_ratio : float
        Verlet skin over the mean grain diameter [-]. The rain falls at sqrt(2 g h_f),
        about 2 m/s, so a skin of a tenth of a grain (the Simulation's default) forces a
        neighbour rebuild every dozen steps; 0.3 rebuilds three times less often for a few
        more candidate pairs.
    lock_level : float
        The friction is raised to ``lock_friction`` below this mean kinetic energy per
        grain, in units of m_mean g D50 [-]; 0 never raises it.
    lock_friction : float
        Friction of the final settling [-].
    young : float, optional
        If given, the grains' contacts are Hertz-Mindlin of this Young's modulus [Pa] (and
        ``poisson``) instead of the linear law of ``kn_over_d`` and ``kt_ratio``.
    poisson : float
        Poisson's ratio of the Hertz-Mindlin grains [-].
    rain_stiffness : float
        The contacts' stiffness while the grains rain, as a fraction of the law's (K_n/D, or
        E for Hertz-Mindlin), in (0, 1] [-]; the step grows as 1/sqrt of it, and the
        hopper's upper layers wait in a queue. A grain of the linear law landing at 2 m/s
        then overlaps its deposit by 1 % of its diameter instead of 0.5 %. Measured for the
        linear law (docs/strata.rst): at 0.25 the paper's dense stratum (mu0 = 0) takes
        0.57-0.61 of the steps (the 4 m cube in 12 minutes, against about 36 estimated on a
        quiet machine) and comes out a little denser: within the seed-to-seed
        spread on the demo's box, beyond the far tighter one of the 4 m cube (e 0.003
        lower, K0 0.01 lower, coordination 0.04 higher), and a frictional rain denser still
        (mu0 = 0.3: e 0.02-0.06 lower on a small box); at 1/16, K0 and the P-wave speed left
        the demo's spread. 1 (the default) is algorithm 4's rain.
    """

    psd: PSD
    size: tuple
    friction: float = 0.0
    fall_height: float = 0.2
    kn_over_d: float = constants.KN_OVER_D50
    kt_ratio: float = constants.KT_RATIO
    restitution: float = 0.5
    rotation: bool = False
    density: float = constants.GRAIN_DENSITY
    ke_tolerance: float = 1e-6
    max_time: float = 20.0
    safety: float = 0.7
    skin_ratio: float = 0.3
    lock_level: float = 1e-3
    lock_friction: float = constants.FRICTION
    young: float | None = None
    poisson: float = 0.25
    rain_stiffness: float = 1.0

    def __post_init__(self):
        lx, ly, lz = (float(v) for v in self.size)
        for name, v in (("box width", lx), ("box length", ly), ("box height", lz)):
            check_positive(name, v, "m")
            if v < 4 * self.psd.d_max:
                raise ParameterError(f"{name} {v:g} m is smaller than four of the largest grains "
                                     f"({4 * self.psd.d_max:g} m)")
        check_nonnegative("friction", self.friction, "-")
        check_nonnegative("fall_height", self.fall_height, "m")
        check_positive("max_time", self.max_time, "s")
        check_positive("ke_tolerance", self.ke_tolerance, "-")
        check_nonnegative("lock_level", self.lock_level, "-")
        check_nonnegative("lock_friction", self.lock_friction, "-")
        check_positive("skin_ratio", self.skin_ratio, "-")
        check_fraction("rain_stiffness", self.rain_stiffness, "the law's stiffness")
        if self.young is not None:
            _ = self.law()  # E and nu checked by the law, with their units
        if not 0.0 < self.safety < 1.0:
            raise ParameterError(f"safety must lie in (0, 1) (a fraction of the critical time "
                                 f"step; a dense bed breaks at 1.0-1.1), got {self.safety:g} [-]")

    #: The version of the algorithm: a change of the code that changes the packings it makes
    #: (the hopper's lattice, the release, the friction lock) raises it, so that the cache
    #: never serves a packing of another algorithm (2: the HCP hopper and the lock; 3: the
    #: time step of 0.7 of the critical one and the wider skin; 4: the critical step
    #: carries the half-step dashpots' factor, 0.81 at e = 0.5). A soft rain
    #: (``rain_stiffness`` < 1, with the hopper's queue) is in the key by that parameter.
    ALGORITHM = 4

    def parameters(self) -> dict:
        """Everything that defines the packing (the cache key with the seed), the algorithm's
        version among it."""
        out = asdict(self)
        for name in ("young", "poisson") if self.young is None else ("kn_over_d", "kt_ratio"):
            del out[name]  # the keys of the law it does not use (the linear strata's as before)
        if not self.soft_rain:
            del out["rain_stiffness"]  # the packings of before it was an option keep their key
        out["algorithm"] = self.ALGORITHM
        out["psd"] = {"d50": self.psd.d50, "cu": self.psd.cu}
        out["size"] = [float(v) for v in self.size]
        return out

    @property
    def soft_rain(self) -> bool:
        """Whether the grains rain at less than the law's stiffness: the procedure whose
        hopper keeps its upper layers in a queue (a full-stiffness rain keeps them in the
        simulation, so that it makes algorithm 4's packings to the last bit)."""
        return self.rain_stiffness < 1.0

    def law(self, stiffness: float = 1.0):
        """The deposition's law: linear, or Hertz-Mindlin if ``young`` is given, with friction
        mu0 and half-step dashpots of ``restitution``; ``stiffness``: the fraction of its
        stiffness (K_n/D or E) [-]."""
        if self.young is not None:
            return HertzMindlin(young=stiffness * self.young, poisson=self.poisson,
                                friction=self.friction, restitution=self.restitution,
                                dashpot="half-step")
        return self._linear_law(stiffness)

    def _linear_law(self, stiffness: float = 1.0) -> LinearCoulomb:
        """The linear law of ``kn_over_d`` (the law the estimate was fitted with)."""
        return LinearCoulomb(kn_over_d=stiffness * self.kn_over_d, kt_ratio=self.kt_ratio,
                             friction=self.friction, restitution=self.restitution,
                             dashpot="half-step")

    def estimate(self, seed: int) -> tuple[int, float]:
        """(grains, seconds): how many grains :meth:`generate` rains for ``seed``, and roughly
        how long it takes on two cores, t ~ N (2.3 ms + N 35 ns) (fitted to 12,722 grains in
        35 s and 140,835 in 17 min on a 2-vCPU AMD EPYC in a slow hour, 2026-12-25, since
        frictionless contacts skip the slider and the planes look at the grains within
        reach; the deeper the box, the longer each grain falls); Hertz-Mindlin grains
        take as many more steps as their critical step is shorter than the linear law's; a
        soft rain takes about 0.25 + 0.75 sqrt(rain_stiffness) of the steps (the rain is
        three quarters of them: 0.61 measured at 0.25 and 0.78 at 0.5 on the demo's box,
        0.57-0.58 at 0.25 on the 4 m cube), each a little cheaper (the hopper's queue)."""
        lx, ly, lz = (float(v) for v in self.size)
        n = len(self.psd.sample_volume(1.05 * 0.64 * lx * ly * lz, np.random.default_rng(seed)))
        seconds = n * (2.3e-3 + 3.5e-8 * n)
        if self.young is not None:  # as many more steps as Hertz's step is shorter
            r = 0.5 * self.psd.d_min
            m = 4.0 / 3.0 * math.pi * r**3 * self.density
            seconds *= (self._linear_law().critical_time_step(r, m)
                        / self.law().critical_time_step(r, m))
        return n, seconds * (0.25 + 0.75 * math.sqrt(self.rain_stiffness))

    #: Generators that set it go on from a checkpoint (:meth:`generate`)
    resumable = True

    def generate(self, seed: int, progress: bool = False, checkpoint=None,
                 checkpoint_every: float | None = None):
        """(ParticleState, PluviationReport) for random ``seed``.

        ``checkpoint``: a path where the deposition's whole state is written every
        ``checkpoint_every`` [s] of wall-clock time (:data:`CHECKPOINT_EVERY` by default).
        If it holds one already (of the same parameters, seed and version), the deposition
        goes on from it, to the packing of the uninterrupted run, bit for bit on the same
        machine, backend and thread count. It is left in place:
        :func:`~rockimpact.io.packings.cached_packing`, which keeps one for every stratum
        it pluviates, removes it once the packing is saved. A write that fails warns, and
        the deposition goes on without it."""
        clock = _WorkClock()
        every = CHECKPOINT_EVERY if checkpoint_every is None else float(checkpoint_every)
        check_positive("checkpoint_every", every, "s")
        sim, resumed_at, earlier = None, -1, []
        if checkpoint is not None and Path(checkpoint).is_file():
            sim, clock, threshold, earlier = self._resume(checkpoint, seed, progress)
            resumed_at = sim.step
        if sim is None:
            sim, threshold = self._deposition(seed)
        hopper, lock = sim.operations

        def settled(s):
            if not hopper.done or lock.stiffness < 1.0 or s.step % 50:
                return False
            return _mean_kinetic_energy(s.particles) < threshold

        # max_time as a time: a soft rain's step changes as its contacts stiffen
        until = When(lambda s: settled(s) or s.time >= self.max_time)
        # a checkpoint is written before the stop is asked: going on, it is asked first
        if resumed_at < 0 or not until(sim):
            context = {"phase": "pluviation", "key": cache_key(self.parameters(), seed),
                       "seed": int(seed), "threshold": threshold, "clock": clock,
                       "sessions": earlier + [_session()]}
            saving = (None if checkpoint is None else
                      Checkpoints(Path(checkpoint), every, clock="wall", best_effort=True))
            with checkpointing(sim, saving, context, seed=seed):
                sim.run(until=until, progress="pluviation" if progress else False)
        packing, report = self._packing(sim, hopper, lock, threshold, seed, clock, resumed_at)
        report.earlier_sessions = ", ".join(earlier)
        return packing, report

    def _deposition(self, seed: int):
        """(the deposition's Simulation, its settling threshold [J]) at its start: the
        hopper's lattice above the box, the hopper and the lock its operations."""
        lx, ly, lz = (float(v) for v in self.size)
        rng = np.random.default_rng(seed)
        diameters = self.psd.sample_volume(1.05 * 0.64 * lx * ly * lz, rng)
        positions = self._column(diameters, lx, ly, rng)
        grains = ParticleState.spheres(positions, 0.5 * diameters, self.density,
                                       rotation=self.rotation)
        grains.flags |= FIXED
        speed = math.sqrt(2.0 * G * self.fall_height)
        grains.velocity[:, 2] = -speed
        hopper = _Hopper(speed, 0.5 * self.psd.d_max, 0.3 * speed, self._layer_height())
        # the dashpots are a device of the deposition: the half-step ones, cheaper and more
        # stable than the second-order ones, which would take 1.6x the steps at 1.25x the cost
        law = self.law(self.rain_stiffness)
        m_g_d = float(np.mean(grains.mass)) * G * self.psd.d50
        lock = _Lock(hopper, self.lock_level * m_g_d, self.lock_friction, self.law,
                     self.rain_stiffness, self.safety,
                     doubling_time=doubling_time(lz, law, grains))
        sim = Simulation(grains, law, planes=box_planes((0, 0, 0), (lx, ly, 1e3)),
                         safety=self.safety, operations=[hopper, lock],
                         skin=self.skin_ratio * float(np.mean(diameters)),
                         max_initial_overlap=0.01)
        if self.soft_rain:
            hopper.hold_back(sim)
        return sim, self.ke_tolerance * m_g_d

    def _resume(self, checkpoint, seed: int, progress: bool):
        """(Simulation, work clock, settling threshold [J], the sessions that wrote it as
        "commit/threads") of the deposition that ``checkpoint`` holds, or an
        UnreadableCheckpoint (a ParameterError) if it cannot be read or is another's."""
        path = Path(checkpoint)
        state, attrs = read_checkpoint(path)
        key = cache_key(self.parameters(), seed)
        if state["phase"] != "pluviation" or state.get("key") != key:
            what = (f"an impact's (its {state['phase']} phase), not a pluviation's"
                    if state["phase"] != "pluviation" else
                    f"of another pluviation (seed {state.get('seed')}, key {state.get('key')}; "
                    f"this one: seed {seed}, key {key}: other parameters, or another version)")
            raise UnreadableCheckpoint(f"checkpoint {path} is {what}: remove it, or name "
                                       "another path")
        warn_if_not_bit_for_bit(attrs)
        sim = state["sim"]
        drop_checkpointers(sim)
        if progress:
            print(f"pluviation: going on from the checkpoint {path} of {attrs['created'][:19]} "
                  f"(step {sim.step:,}, {sim.time:.3g} s simulated, "
                  f"{state['clock'].seconds() / 60:.0f} min of work)",
                  file=sys.stderr, flush=True)
        # (a checkpoint of before the sessions were kept: the session that wrote it)
        sessions = state.get("sessions") or [_session(attrs)]
        return sim, state["clock"], state["threshold"], list(sessions)

    def _packing(self, sim, hopper, lock, threshold: float, seed: int, clock: _WorkClock,
                 resumed_at: int):
        """(packing, report) of the deposition that ``sim`` ran, or a SettlingError."""
        lx, ly, lz = (float(v) for v in self.size)
        p = sim.particles
        ke = _mean_kinetic_energy(p)
        if not hopper.done or lock.stiffness < 1.0 or ke >= threshold:
            raise SettlingError(
                f"the packing did not settle in {sim.time:.3g} s (max_time): mean kinetic energy "
                f"per grain {ke:.3g} J against the criterion {threshold:.3g} J"
                + ("" if hopper.done else "; grains were still in the hopper")
                + ("" if lock.stiffness >= 1.0 else "; the contacts were still being stiffened"))
        keep = p.position[:, 2] + p.radius <= lz
        packing = ParticleState.spheres(p.position[keep], p.radius[keep], self.density,
                                        rotation=self.rotation)
        probe = min(0.35 * min(lx, ly), 0.35 * lz)
        m = measure_sphere(sim.particles, sim.contacts, (0.5 * lx, 0.5 * ly, 0.5 * lz), probe)
        sxx, syy, szz = np.diag(m.stress)
        d = realised(2.0 * packing.radius)
        report = PluviationReport(
            n_grains=len(packing), void_ratio=m.void_ratio, porosity=m.porosity,
            solid_fraction=1.0 - m.porosity, density=self.density * (1.0 - m.porosity),
            k0=float(0.5 * (sxx + syy) / szz) if szz else float("nan"),
            coordination=m.coordination, settling_time=sim.time,
            seconds=clock.seconds(), d10=d["d10"], d50=d["d50"], d60=d["d60"],
            seed=int(seed), steps=int(sim.step),
            lock_time=float("nan") if lock.time is None else float(lock.time),
            stiff_time=float("nan") if lock.stiff_time is None else float(lock.stiff_time),
            resumed_at_step=resumed_at)
        return packing, report

    def _spacing(self) -> float:
        """The hopper lattice's nearest-neighbour distance [m]."""
        return 1.02 * self.psd.d_max

    def _layer_height(self) -> float:
        """The distance between the hopper lattice's layers [m]."""
        return self._spacing() * math.sqrt(2.0 / 3.0)

    def _column(self, diameters, lx, ly, rng):
        """Frozen hexagonal close-packed lattice (ABAB layers, nearest neighbours 1.02 d_max
        apart; 1.4 times the grains per height of a cubic lattice, so the rain is denser) above
        the box, each grain jittered in a horizontal disc small enough that no two overlap and
        none touches a wall: positions (n, 3) [m]."""
        a = self._spacing()
        row, layer_height = a * math.sqrt(3.0) / 2.0, self._layer_height()
        shift = np.array([0.5 * a, a / (2.0 * math.sqrt(3.0))])  # B layers over A's hollows
        # the lattice spans nx a in x (odd rows and B layers shifted by a/2) and
        # (ny - 1) row + shift_y in y; half a spacing stays free next to every wall
        nx = int((lx - a) // a)
        ny = int((ly - a - shift[1]) // row) + 1 if ly >= a + shift[1] else 0
        if nx < 1 or ny < 1:
            raise ParameterError(f"the box ({lx:g} m x {ly:g} m) is too small for grains of "
                                 f"{self.psd.d_max:g} m")
        ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        plane = np.column_stack([(ix + 0.5 * (iy % 2)).ravel() * a, iy.ravel() * row])
        # centre the lattice (A and B together) in the box
        span = plane.max(axis=0) + shift
        plane += 0.5 * (np.array([lx, ly]) - span)
        n, per_layer = len(diameters), len(plane)
        k = np.arange(n)
        layer = k // per_layer
        xy = plane[k % per_layer] + shift * (layer % 2)[:, None]
        angle = rng.uniform(0.0, 2.0 * math.pi, n)
        radius = 0.45 * (a - diameters) * np.sqrt(rng.uniform(0.0, 1.0, n))
        xy += radius[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
        z = layer_height * layer + a + self.psd.d_max
        return np.column_stack([xy, z])
