"""Breakage: grains whose contact stress reaches their strength are replaced by inscribed
fragments, inside the step (``../shared/reference/crushing.md``, section 7).

At the start of every step (an :class:`~rockimpact.roles.Operation`, before the half-kick,
on the forces of the last step's end):

1. each grain's largest contact loading (sigma_F / sigma_lim)^2 against the other grains,
   the planes, the block and the facet walls (:mod:`rockimpact.dem.kernels.crushing`);
2. the grains at or above 1, of diameter at least the comminution limit ``d_lim`` and not of
   prescribed motion, break, in the order of their ids: each is replaced by the fragments
   of the split table (:mod:`.splits`), turned by a random rotation, each with a fresh
   strength for its own diameter, the parent's velocity field (v + w x r) and spin, no
   contact history; the fragments are not checked again before the next step;
3. the lists are rebuilt and the forces recomputed on the fragments (no time increment);
   the ledger books as ``breakage`` what the grains' kinetic, potential and elastic energy
   lost (the fines' share of the parents' mass and motion, and what the inscribed
   fragments' smaller overlaps and lost springs released: never negative, crushing.md
   4.5), so that the balance stays closed;
4. if the lightest fragment lowers the critical step below dt / ``safety``, the step is
   lowered to ``safety`` of it (a scene whose step must not change sets it at the start
   from :meth:`Breakage.with_smallest_fragment`, and it is never lowered).

Every random number is drawn from a stream keyed by (seed, grain id): the first grains'
strengths by their ids, a parent's rotation and its fragments' strengths by the parent's
id, so the same seed breaks the same grains the same way on any number of threads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...errors import (ParameterError, RockImpactError, TimeStepError, check_fraction,
                       check_positive)
from ...flags import FIXED
from ...roles import Operation
from ...state import ParticleState
from ..kernels import crushing as numba_criterion
from ..reference import crushing as numpy_criterion
from .splits import SHRINK, fragments, random_rotation, retained_fraction, split_table
from .strength import GrainStrength, overlap_threshold

#: The kernels of the criterion by backend
CRITERION = {"numba": numba_criterion, "numpy": numpy_criterion}


def passing(sizes, diameter, mass, fines_mass: float = 0.0, fines_below: float = 0.0):
    """The mass fraction finer than each of ``sizes`` [m] [-]: grains of ``diameter`` [m]
    and ``mass`` [kg] (a grain counts once ``sizes`` reaches its diameter), and
    ``fines_mass`` [kg] spread uniformly by mass over 0 to ``fines_below`` [m] (the fines
    are below the model's resolution; fragments may be finer than that too)."""
    order = np.argsort(diameter)
    d = np.asarray(diameter, dtype=np.float64)[order]
    cum = np.concatenate([[0.0], np.cumsum(np.asarray(mass, dtype=np.float64)[order])])
    sizes = np.asarray(sizes, dtype=np.float64)
    grains = cum[np.searchsorted(d, sizes, side="right")]
    fines = fines_mass * (np.minimum(sizes / fines_below, 1.0) if fines_below > 0 else 1.0)
    return (grains + fines) / (cum[-1] + fines_mass)


def grading(diameter, mass, fines_mass: float = 0.0, fines_below: float = 0.0) -> dict:
    """D10, D50, D60 by mass [m] of grains of ``diameter`` [m] and ``mass`` [kg], with
    ``fines_mass`` [kg] spread uniformly by mass over 0 to ``fines_below`` [m]
    (:func:`passing`, inverted on the grains' sizes and a fine grid), and the fines'
    fraction of the mass [-]."""
    d = np.asarray(diameter, dtype=np.float64)
    top = float(d.max())
    grid = np.unique(np.concatenate([d, np.linspace(0.0, max(top, fines_below), 2001)]))
    curve = passing(grid, d, mass, fines_mass, fines_below)
    at = {f"d{p}": float(grid[np.searchsorted(curve, p / 100.0)]) for p in (10, 50, 60)}
    return {**at, "fines_fraction": float(fines_mass / (np.sum(mass) + fines_mass))}


def _free_grains(particles: ParticleState) -> tuple[np.ndarray, np.ndarray]:
    """The diameters [m] and masses [kg] (copies) of the grains not of prescribed motion."""
    free = (particles.flags & FIXED) == 0
    return 2.0 * particles.radius[free], particles.mass[free]


class CapacityError(RockImpactError):
    """Breakage would make more grains than the capacity set for the run."""


@dataclass
class BreakageLog:
    """Every break of a run, one entry each (SI units).

    Attributes
    ----------
    time : list of float
        [s]
    step : list of int
    parent : list of int
        The broken grain's id.
    diameter : list of float
        Its diameter [m].
    ratio : list of float
        Its loading (sigma_F / sigma_lim)^2 when it broke [-].
    sigma_lim : list of float
        Its strength [Pa].
    mass_lost : list of float
        The mass the split gave to the fines [kg].
    born : list of int
        The step the broken grain was made in (-1: one of the first grains).
    """

    time: list = field(default_factory=list)
    step: list = field(default_factory=list)
    parent: list = field(default_factory=list)
    diameter: list = field(default_factory=list)
    ratio: list = field(default_factory=list)
    sigma_lim: list = field(default_factory=list)
    mass_lost: list = field(default_factory=list)
    born: list = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.parent)


class Breakage(Operation):
    """Crushable grains (module docstring), under a Hertzian law
    (:class:`~rockimpact.dem.laws.HertzMindlin`: the criterion reads its E*).

    Parameters
    ----------
    strength : GrainStrength
        sigma_lim,0, d_0, the size effect and the scatter.
    comminution_limit : float
        d_lim: grains smaller than this never break [m].
    split : str or (n, 4) array
        The split table (:data:`~.splits.SPLITS`), "hexlet-14" by default.
    capacity : int, optional
        The most grains the run may hold [-]; a break beyond it raises
        :class:`CapacityError` (default: three times the grains at the first step, and
        1,000 more).
    seed : int
        Seed of the strengths and rotations [-].
    safety : float, optional
        The largest fraction of the critical step the run may take after a break [-]
        (default: the run's fraction when breakage starts).
    trigger : Trigger, optional
        When it checks; by default every step (loads ramp within a few hundred steps in an
        impact: a check every N steps would let them overshoot).

    Attributes
    ----------
    log : BreakageLog
    mass_lost : float
        The fines' mass [kg].
    energy : float
        What the breaks took from the grains' energy [J] (the ledger's ``breakage``).
    fines_energy : float
        The fines' share of it: the kinetic and potential energy of the mass they took [J].
    releases : list of (int, float)
        Each breaking step and what its splits released beyond the fines' share [J]: the
        contacts' elastic energy and the spin, never negative (crushing.md 4.5).
    initial_mass : float
        The mass of the grains (not of prescribed motion) when breakage started [kg].
    dt_lowered : int
        How many times a break lowered the time step.
    """

    def __init__(self, strength: GrainStrength, comminution_limit: float,
                 split="hexlet-14", capacity: int | None = None, seed: int = 1,
                 safety: float | None = None, trigger=None):
        if not isinstance(strength, GrainStrength):
            raise ParameterError(f"strength must be a GrainStrength, got {type(strength).__name__}")
        check_positive("comminution_limit", comminution_limit, "m")
        if capacity is not None and int(capacity) < 1:
            raise ParameterError(f"capacity must be a positive number of grains, got {capacity}")
        self.strength = strength
        self.comminution_limit = float(comminution_limit)
        self.table = split_table(split)
        self.kept = retained_fraction(self.table)
        self._lost = 1.0 - self.kept * (1.0 - SHRINK) ** 3  # of a parent's mass, to the fines
        self.capacity = None if capacity is None else int(capacity)
        self.seed = int(seed)
        if safety is not None:
            check_fraction("safety", safety, "the critical time step")
        self.safety = safety
        self.trigger = trigger
        self.log = BreakageLog()
        self.mass_lost = 0.0
        self.energy = 0.0
        self.fines_energy = 0.0
        self.initial_mass = None
        self.grading_before = None
        self._before = None  # the grains' diameters [m] and masses [kg] at the start
        self.dt_lowered = 0
        self.releases = []
        self._sigma = None  # strength by grain id [Pa] (NaN: not drawn yet)
        self._born = None  # the step each grain id was made in (-1: the first grains)
        self._next_id = 0

    # ------------------------------------------------------------------ set-up
    def _start(self, sim) -> None:
        law = sim.law
        if not callable(getattr(law, "effective_moduli", None)):
            raise ParameterError(f"breakage needs a Hertzian law with effective moduli (E*): "
                                 f"the criterion is a Hertz contact pressure; got {law}")
        p = sim.particles
        if p.ids.min(initial=0) < 0:
            raise ParameterError("breakage keys its strengths by grain id: ids must be >= 0")
        order = np.argsort(p.ids)
        self._sigma = np.full(int(p.ids.max(initial=-1)) + 1, np.nan)
        self._born = np.full(self._sigma.size, -1, dtype=np.int64)
        self._sigma[p.ids[order]] = self.strength.draw(2.0 * p.radius[order],
                                                       np.random.default_rng([self.seed, 0]))
        self._next_id = int(p.ids.max(initial=-1)) + 1
        self._before = _free_grains(p)
        self.initial_mass = float(self._before[1].sum())
        #: The grains' D10, D50, D60 when breakage started [m]
        self.grading_before = grading(*self._before)
        if self.capacity is None:
            self.capacity = 3 * len(p) + 1000
        if self.safety is None:
            self.safety = sim.dt / sim.dt_critical
        if len(p) > self.capacity:
            raise CapacityError(f"the run starts with {len(p)} grains, above the capacity "
                                f"{self.capacity}")

    def smallest_fragment_radius(self, particles: ParticleState) -> float:
        """The smallest radius breakage can make from ``particles`` [m]: the smallest
        fragment of a grain of the comminution limit (fragments break again, so some may
        come as close to d_lim as the table allows), or the smallest grain if none may
        break."""
        r = particles.radius
        smallest = float(r.min())
        if (2.0 * r >= self.comminution_limit).any():
            fragment = 0.5 * self.comminution_limit * float(self.table[:, 3].min())
            smallest = min(smallest, fragment * (1.0 - SHRINK))
        return smallest

    def with_smallest_fragment(self, particles: ParticleState) -> ParticleState:
        """``particles`` and the smallest fragment breakage can make from them, of the
        densest grain's density: what sets the step at the start, so that no break lowers
        it (:func:`~rockimpact.dem.checks.time_step_limits` of these)."""
        r = self.smallest_fragment_radius(particles)
        density = float(np.max(particles.mass / (4.0 / 3.0 * math.pi * particles.radius**3)))
        fragment = ParticleState.spheres([particles.position[0]], r, density)
        fragment.ids[:] = int(particles.ids.max()) + 1
        return ParticleState.joined(particles, fragment)

    # ------------------------------------------------------------------ the criterion
    def stress_ratio(self, sim) -> np.ndarray:
        """(sigma_F / sigma_lim)^2 of each grain's most loaded contact now (n,) [-]."""
        if self._sigma is None:
            self._start(sim)
        k = CRITERION[sim.backend]
        p, c = sim.particles, sim.contacts
        sigma = self._strengths(p)
        e_grain, _ = sim.law.effective_moduli("grain")
        e_rigid, _ = sim.law.effective_moduli("rigid")
        thr_grain, thr_rigid = overlap_threshold(sigma, e_grain), overlap_threshold(sigma, e_rigid)
        ratio = np.zeros(len(p))
        k.pair_stress_ratio(p.position, p.radius, c.offsets, c.partners, c.active, c.t_offsets,
                            c.t_pairs, thr_grain, ratio)
        if sim.planes:
            k.plane_stress_ratio(p.position, p.radius, sim.forces._plane_point,
                                 sim.forces._plane_normal, thr_rigid, ratio)
        if sim.block is not None and c.block_grains.size:
            k.sphere_stress_ratio(p.position, p.radius, c.block_grains, sim.block.position,
                                  float(sim.block.radius), thr_rigid, ratio)
        for wall, fc in zip(sim.facet_walls, c.facets):
            if fc.grain.size:
                k.facet_stress_ratio(p.position, p.radius, fc.grain, fc.facet, wall.vertices,
                                     wall.triangles, thr_rigid, ratio)
        return ratio

    def strength_of(self, ids) -> np.ndarray:
        """The strengths sigma_lim of the grains of ``ids`` [Pa]."""
        return self._sigma[np.asarray(ids)]

    def _strengths(self, p: ParticleState) -> np.ndarray:
        """The grains' strengths [Pa]; grains that other code added since get theirs now,
        each from a stream keyed by its id."""
        self._grow(int(p.ids.max(initial=-1)) + 1)
        sigma = self._sigma[p.ids]
        for r in np.flatnonzero(np.isnan(sigma)):
            rng = np.random.default_rng([self.seed, 2, int(p.ids[r])])
            sigma[r] = self._sigma[p.ids[r]] = self.strength.draw(2.0 * p.radius[r], rng)[0]
        self._next_id = max(self._next_id, self._sigma.size)
        return sigma

    def _grow(self, size: int) -> None:
        """Room in the by-id arrays for ids below ``size``."""
        if size > self._sigma.size:
            extra = size - self._sigma.size
            self._sigma = np.concatenate([self._sigma, np.full(extra, np.nan)])
            self._born = np.concatenate([self._born, np.full(extra, -1, dtype=np.int64)])

    # ------------------------------------------------------------------ the break
    def apply(self, sim) -> None:
        ratio = self.stress_ratio(sim)
        p = sim.particles
        broken = ((ratio >= 1.0) & (2.0 * p.radius >= self.comminution_limit)
                  & ((p.flags & FIXED) == 0))
        if not broken.any():
            return
        rows = np.flatnonzero(broken)
        rows = rows[np.argsort(p.ids[rows])]
        n_frag = self.table.shape[0]
        after = len(p) + (n_frag - 1) * rows.size
        if after > self.capacity:
            raise CapacityError(
                f"{rows.size} grains break at t = {sim.time:.6g} s (step {sim.step}): "
                f"{after} grains, above the capacity of {self.capacity}; set a larger "
                "capacity (or a larger comminution_limit)")
        added = self._fragments(p, rows, sim.step)
        self._check_step(sim, added)
        before = self._state_energy(sim)
        fines = self._fines_energy(sim, rows)
        for r in rows:
            self._record(sim, p, r, ratio[r])
        sim.replace_grains(~broken, added)
        booked = before - self._state_energy(sim)
        sim.ledger.book(breakage=booked)
        self.energy += booked
        self.fines_energy += fines
        self.releases.append((sim.step, booked - fines))
        if sim.dt > self.safety * sim.dt_critical * (1.0 + 1e-12):
            sim.dt = self.safety * sim.dt_critical
            self.dt_lowered += 1

    def _check_step(self, sim, added: ParticleState) -> None:
        """Refuse, before anything changes, fragments that would lower the step of a run
        with a far field (its integrator and its subcycles keep one step)."""
        if sim.farfield is None:
            return
        from ..checks import critical_time_step

        light = int(np.argmin(added.mass))
        trial = ParticleState.joined(sim.particles, added.subset([light]))
        critical, component = critical_time_step(
            sim.law, trial, sim.farfield, sim.coupler.subcycle if sim.coupler else 1, sim.block)
        if sim.dt > self.safety * critical * (1.0 + 1e-12):
            raise TimeStepError(
                f"the fragments of the grains breaking at step {sim.step} would lower the "
                f"critical step to {critical:.4g} s ({component}), and dt = {sim.dt:.4g} s is "
                f"above {self.safety:g} of it; a far field keeps its step: set dt at the start "
                "from Breakage.with_smallest_fragment (no grain was broken)")

    def _fragments(self, p: ParticleState, rows: np.ndarray, step: int) -> ParticleState:
        """The fragments of grains ``rows`` made at ``step``, with new ids and strengths."""
        n_frag = self.table.shape[0]
        parts = {name: [] for name in ("position", "radius", "velocity", "omega", "flags",
                                       "density")}
        sigma = []
        for r in rows:
            rng = np.random.default_rng([self.seed, 1, int(p.ids[r])])
            x, rad, v = fragments(self.table, p.position[r], float(p.radius[r]), p.velocity[r],
                                  p.angular_velocity[r], random_rotation(rng))
            sigma.append(self.strength.draw(2.0 * rad, rng))
            density = p.mass[r] / (4.0 / 3.0 * math.pi * p.radius[r] ** 3)
            for name, value in (("position", x), ("radius", rad), ("velocity", v),
                                ("omega", np.tile(p.angular_velocity[r], (n_frag, 1))),
                                ("flags", np.full(n_frag, p.flags[r], dtype=np.uint8)),
                                ("density", np.full(n_frag, density))):
                parts[name].append(value)
        cat = {name: np.concatenate(v) for name, v in parts.items()}
        mass = 4.0 / 3.0 * math.pi * cat["radius"] ** 3 * cat["density"]
        n = mass.shape[0]
        ids = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        self._grow(int(ids[-1]) + 1)
        self._sigma[ids] = np.concatenate(sigma)
        self._born[ids] = step
        return ParticleState(position=cat["position"], velocity=cat["velocity"],
                             angular_velocity=cat["omega"], radius=cat["radius"], mass=mass,
                             inertia=0.4 * mass * cat["radius"] ** 2, force=np.zeros((n, 3)),
                             torque=np.zeros((n, 3)), flags=cat["flags"], ids=ids)

    def _record(self, sim, p: ParticleState, r: int, ratio: float) -> None:
        lost = float(p.mass[r]) * self._lost
        self.mass_lost += lost
        log = self.log
        log.time.append(sim.time)
        log.step.append(sim.step)
        log.parent.append(int(p.ids[r]))
        log.diameter.append(2.0 * float(p.radius[r]))
        log.ratio.append(float(ratio))
        log.sigma_lim.append(float(self._sigma[p.ids[r]]))
        log.mass_lost.append(lost)
        log.born.append(int(self._born[p.ids[r]]))

    def _fines_energy(self, sim, rows) -> float:
        """Kinetic and potential energy of the mass the splits of ``rows`` give to the fines
        (their share of the parents' translation, at the parents' centres) [J]."""
        p = sim.particles
        lost = p.mass[rows] * self._lost
        v2 = np.sum(p.velocity[rows] ** 2, axis=1)
        return float(np.sum(lost * (0.5 * v2 - p.position[rows] @ sim.gravity)))

    @staticmethod
    def _state_energy(sim) -> float:
        """The grains' and the block's kinetic, rotational, potential and elastic energy [J]."""
        e = sim.energy()
        return e.kinetic + e.rotational + e.potential + e.elastic

    # ------------------------------------------------------------------ summary
    def grading_now(self, particles: ParticleState) -> dict:
        """D10, D50, D60 [m] of ``particles`` (not of prescribed motion) and the fines, and
        the fines' fraction [-] (:func:`grading`)."""
        return grading(*_free_grains(particles), self.mass_lost, self.comminution_limit)

    def grading_table(self, particles: ParticleState, points: int = 60):
        """The grain-size curves before and now: a :class:`~rockimpact.tables.Table` of
        ``d`` [m] (log-spaced from a quarter of d_lim to the largest grain) and the mass
        fractions finer, ``passing_before`` and ``passing_after`` (fines included) [-]."""
        from ...tables import Table

        now = _free_grains(particles)
        d_before, m_before = self._before or now
        sizes = np.geomspace(0.25 * self.comminution_limit, float(d_before.max()), points)
        before = passing(sizes, d_before, m_before)
        after = passing(sizes, *now, self.mass_lost, self.comminution_limit)
        return Table.from_array(("d", "passing_before", "passing_after"),
                                np.column_stack([sizes, before, after]),
                                {"d": "m", "passing_before": "-", "passing_after": "-"})

    def report(self, particles: ParticleState | None = None) -> dict:
        """Breaks, fines and energy of the run so far (SI units); with ``particles``, the
        grading before and now."""
        out = {} if particles is None or self.grading_before is None else {
            **{f"{k}_before": v for k, v in self.grading_before.items() if k != "fines_fraction"},
            **{f"{k}_after": v for k, v in self.grading_now(particles).items()
               if k != "fines_fraction"}}
        return {**out, "breaks": len(self.log), "mass_lost": self.mass_lost,
                "fines_fraction": (self.mass_lost / self.initial_mass
                                   if self.initial_mass else 0.0),
                "breakage_energy": self.energy, "fines_energy": self.fines_energy,
                "released_energy": self.energy - self.fines_energy,
                "dt_lowered": self.dt_lowered, "split_kept": self.kept,
                "comminution_limit": self.comminution_limit, "seed": self.seed}
