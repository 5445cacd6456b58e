"""Simulation: owns the state, the clock and the components, and runs the phase loop."""

from __future__ import annotations

import time as _time
import warnings
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import constants
from .coupling.energy import CoupledEnergy
from .dem.checks import check_initial_overlap, time_step, time_step_limits
from .dem.integrator import VelocityVerlet
from .dem.interactions import BACKENDS, ContactForces
from .dem.laws import LinearCoulomb
from .dem.ledger import EnergyBudget, GrainLedger
from .dem.neighbours import FAST_SKIN_STEPS, NeighbourList
from .dem.walls import FacetWall, Plane
from .errors import ParameterError, TimeStepError, check_positive
from .progress import ProgressBar
from .roles import ContactLaw, Coupler, FarField, FarFieldEnergy, NodalLoads, Operation, Recorder
from .state import BlockState, ContactState, ParticleState, read_only
from .triggers import At, Trigger

__all__ = ["EnergyBudget", "FarFieldFields", "PHASES", "Simulation", "Snapshot"]

_NO_LOADS = NodalLoads(np.zeros(0, dtype=np.int64), np.zeros((0, 3)))

#: The phases of a step, as :attr:`Simulation.phase_seconds` times them: the operations,
#: the first half-kick and drift (grains, block, facet vertices), the neighbour update,
#: the contact forces (grain pairs, block, facets), the far field (the coupler's send,
#: step and receive), the gather and second half-kick, the recorders.
PHASES = ("operations", "drift", "neighbours", "contact_forces", "far_field", "gather_kick",
          "recorders")


def _gravity_vector(gravity) -> np.ndarray:
    g = np.array(gravity, dtype=np.float64)
    if g.shape != (3,) or not np.isfinite(g).all():
        raise ParameterError(f"gravity must be a finite 3-vector [m/s2], got {gravity!r}")
    return g


@dataclass(frozen=True)
class FarFieldFields:
    """The far field as recorders see it.

    Attributes
    ----------
    displacement, velocity : (nn, 3) float arrays
        Nodal displacement [m] and velocity [m/s] (read-only).
    energy : FarFieldEnergy
        Its ledger [J].
    """

    displacement: np.ndarray
    velocity: np.ndarray
    energy: FarFieldEnergy


@dataclass
class Snapshot:
    """What recorders see at the end of a step: read-only views of the state (made when first
    read), copies of the block, and the energy ledgers on request (computed once per
    snapshot).

    Attributes
    ----------
    time : float
        [s]
    step : int
    dt : float
        [s]
    particles : ParticleState
        Read-only views.
    contacts : ContactState
        Read-only views of the pair list, its forces and every history.
    block : BlockState or None
        A copy.
    farfield : FarFieldFields or None
    """

    time: float
    step: int
    dt: float
    _particles: Callable[[], ParticleState] = field(repr=False)
    _contacts: Callable[[], ContactState] = field(repr=False)
    block: BlockState | None
    farfield: FarFieldFields | None
    _energy: Callable[[], EnergyBudget] = field(repr=False)
    _coupled_energy: Callable[[], CoupledEnergy] = field(repr=False)

    def _once(self, name: str, kind: type):
        """Field ``name``: a function until first read, then the ``kind`` it returned."""
        value = getattr(self, name)
        if not isinstance(value, kind):
            value = value()
            setattr(self, name, value)
        return value

    # the views are made on first use: a recorder of the block alone needs none of them
    @property
    def particles(self) -> ParticleState:
        return self._once("_particles", ParticleState)

    @property
    def contacts(self) -> ContactState:
        return self._once("_contacts", ContactState)

    def energy(self) -> EnergyBudget:
        """The grains' and block's ledger [J]."""
        return self._once("_energy", EnergyBudget)

    def coupled_energy(self) -> CoupledEnergy:
        """The ledger of grains, block and far field [J]."""
        return self._once("_coupled_energy", CoupledEnergy)


class Simulation:
    """A DEM scene and its run.

    Parameters
    ----------
    particles : ParticleState
        The grains (changed in place; re-sorted in space at neighbour rebuilds; replaced by
        a new state when grains come or go, :meth:`replace_grains`: read
        ``sim.particles`` again after a step).
    law : ContactLaw
        Contact law of every contact (grain-grain, grain-wall, grain-block); by default the
        paper's (K_n/D50 = 90 MPa, k_t/k_n = 0.25, mu = 0.35, no dashpots).
    planes : list of Plane
        Infinite fixed planes.
    facet_walls : list of FacetWall
        Triangle walls with prescribed vertex motion.
    block : BlockState, optional
        The rigid spherical block.
    gravity : (3,) float
        [m/s2].
    dt : float, optional
        Time step [s]; by default ``safety`` x the critical step. A step above the
        critical one raises :class:`TimeStepError`.
    safety : float
        Fraction of the critical step used when ``dt`` is not given [-].
    skin : float, optional
        Verlet skin [m]; default 0.1 x the mean grain diameter.
    block_skin : float, optional
        Skin of the block's list [m]; default 4 x ``skin``.
    fast_skin : float
        Largest half-skin of a fast grain over the common one [-] (>= 1; 1, the default:
        one skin for all). A grain fast at a rebuild gets a half-skin of what it travels in
        ``fast_skin_steps`` steps, within [1, ``fast_skin``] x skin/2, so that the few
        grains an impact throws set off fewer rebuilds
        (:mod:`rockimpact.dem.neighbours`; results move by round-off alone).
    fast_skin_steps : float
        See ``fast_skin`` [-].
    max_initial_overlap : float
        Largest overlap allowed at the start, as a fraction of the smaller radius [-].
    allow_supercritical : bool
        Accept ``dt`` above the critical step (stability studies only).
    backend : {"numba", "numpy"}
        Compiled kernels or their NumPy reference.
    farfield : FarField, optional
        The continuum around the grains (by default the coupler's).
    coupler : Coupler, optional
        Couples ``farfield`` to the grains; its walls join ``facet_walls``.
    operations, recorders : lists
        Components fired on their triggers.

    Notes
    -----
    The phase loop of one step (velocity Verlet, everything synchronised at the step's
    end; :mod:`rockimpact.dem.integrator`)::

        for each step:
            operations whose trigger fires             (change state or components)
            half-kick v += dt/2 F/m, drift x += dt v   (grains, block, facet vertices)
            neighbour update, only if the skin is exceeded
            contact forces: grain-grain, block, facets (histories updated)
            coupler.advance: send -> far field advances -> receive (facet velocities)
            gather forces and half-kick v += dt/2 F/m  (grains, with planes; block)
            clock: t += dt, step += 1
            non-finite check; recorders whose trigger fires; stop if ``until`` fires

    A scene without a block, facets, far field, operations or recorders skips those
    phases. Assigning ``sim.law``, ``sim.gravity`` or ``sim.planes`` refreshes what depends
    on them; operations that change the grains' masses or flags are followed by
    :meth:`refresh`.
    """

    def __init__(self, particles: ParticleState, law: ContactLaw | None = None,
                 planes: list[Plane] | None = None, facet_walls: list[FacetWall] | None = None,
                 block: BlockState | None = None,
                 gravity=(0.0, 0.0, -constants.GRAVITY), dt: float | None = None,
                 safety: float = 0.1, skin: float | None = None,
                 block_skin: float | None = None, fast_skin: float = 1.0,
                 fast_skin_steps: float = FAST_SKIN_STEPS, max_initial_overlap: float = 0.05,
                 allow_supercritical: bool = False, backend: str = "numba",
                 farfield: FarField | None = None, coupler: Coupler | None = None,
                 operations: list[Operation] | None = None,
                 recorders: list[Recorder] | None = None):
        if backend not in BACKENDS:
            raise ParameterError(f"backend must be one of {sorted(BACKENDS)}, got {backend!r}")
        particles.validate()
        self.particles = particles
        self._planes = list(planes or [])
        self.facet_walls = list(facet_walls or [])
        self.block = block
        self._gravity = _gravity_vector(gravity)
        self.backend = backend
        self._attach_far_field(farfield, coupler)
        self.operations = list(operations or [])
        self.recorders = list(recorders or [])
        self.time = 0.0
        self.step = 0
        self.wall_seconds = 0.0
        #: Wall-clock seconds spent in each phase of the loop (:data:`PHASES`), summed
        self.phase_seconds = dict.fromkeys(PHASES, 0.0)
        self.ledger = GrainLedger(BACKENDS[backend])
        law = law if law is not None else LinearCoulomb(kn_over_d=constants.KN_OVER_D50)
        self.forces = ContactForces(law, self._planes, len(particles),
                                    block is not None or bool(self.facet_walls), backend)
        self.integrator = VelocityVerlet(self._gravity, backend)
        self.contacts = ContactState(plane_shear=np.zeros((len(particles), len(self.planes), 3)))
        self.refresh()

        #: Whether ``dt`` may exceed the critical step (stability studies)
        self.allow_supercritical = bool(allow_supercritical)
        self._dt = None
        self._update_critical(law, block)
        self._dt = time_step(dt, safety, self.dt_critical, self.dt_critical_component,
                             self.allow_supercritical)

        n = len(particles)
        mean_d = 2.0 * float(particles.radius.mean()) if n else 0.1
        self.skin = float(skin) if skin is not None else 0.1 * mean_d
        check_positive("skin", self.skin, "m")
        block_skin = float(block_skin) if block_skin is not None else 4.0 * self.skin
        if not block_skin >= 2.0 * self.skin:
            # between two full rebuilds a grain may travel one skin from where the block
            # list saw it: the block's skin must cover that and its own half
            raise ParameterError(f"block_skin must be >= 2 skin = {2 * self.skin:g} m, "
                                 f"got {block_skin:g} [m]")
        self.neighbours = NeighbourList(self.skin, block_skin, BACKENDS[backend], fast_skin,
                                        fast_skin_steps)
        self._rebuild()
        check_initial_overlap(particles, self.contacts, block, self.planes, self.facet_walls,
                              max_initial_overlap)
        # velocity Verlet starts from the forces of the initial state
        self._contact_forces(0.0)
        self._kick(0.0)

    # ------------------------------------------------------------------ set-up
    def _attach_far_field(self, farfield, coupler) -> None:
        if coupler is not None:
            if farfield is not None and farfield is not coupler.far_field:
                raise ParameterError("the coupler couples another far field than `farfield`")
            farfield = coupler.far_field
            for wall in coupler.walls:  # the coupler's interface is a wall too
                if not any(wall is w for w in self.facet_walls):
                    self.facet_walls.append(wall)
        self.farfield, self.coupler = farfield, coupler

    @property
    def gravity(self) -> np.ndarray:
        """Acceleration of gravity (3,) [m/s2]; assign a new vector to change it."""
        return self._gravity

    @gravity.setter
    def gravity(self, gravity) -> None:
        self._gravity = _gravity_vector(gravity)
        self.integrator.gravity = self._gravity

    @property
    def planes(self) -> list[Plane]:
        """The fixed planes; assign a new list to change them (their contacts start afresh)."""
        return self._planes

    @planes.setter
    def planes(self, planes) -> None:
        self._planes = list(planes)
        self.forces.planes = self._planes
        self.contacts.plane_shear = np.zeros((len(self.particles), len(self._planes), 3))
        # every grain looks at the new planes until the next rebuild marks those within reach
        self.contacts.plane_near = None
        self.refresh()

    @property
    def law(self) -> ContactLaw:
        """The contact law; assigning a new one takes effect at the next force evaluation
        (its kernels are compiled, once per law class)."""
        return self.forces.law

    @law.setter
    def law(self, law: ContactLaw) -> None:
        self._update_critical(law, self.block, f"the law {law}")
        self.forces.law = law

    @property
    def dt(self) -> float:
        """The time step [s]; a new one above :attr:`dt_critical` raises
        :class:`TimeStepError` unless :attr:`allow_supercritical`."""
        return self._dt

    @dt.setter
    def dt(self, dt: float) -> None:
        self._dt = time_step(dt, 1.0, self.dt_critical, self.dt_critical_component,
                             self.allow_supercritical)

    def _update_critical(self, law: ContactLaw, block: BlockState | None,
                         change: str = "", refuse: bool = True) -> None:
        """Set :attr:`time_step_limits` and :attr:`dt_critical` for ``law`` and ``block``;
        if the step now exceeds the critical one, refuse the ``change`` (nothing is set),
        unless not ``refuse`` (a change already made, whose caller sets the step)."""
        limits = time_step_limits(law, self.particles, block, self.farfield,
                                  self.coupler.subcycle if self.coupler else 1)
        reason = min(limits, key=limits.get)
        if (refuse and self._dt is not None and self._dt > limits[reason]
                and not self.allow_supercritical):
            raise TimeStepError(f"{change} lowers the critical time step to "
                                f"{limits[reason]:.4g} s ({reason}), below the step "
                                f"dt = {self._dt:.4g} s; lower dt first")
        #: The critical step of each component [s] (:func:`~.dem.checks.time_step_limits`)
        self.time_step_limits = limits
        #: The smallest of them [s], and whose it is
        self.dt_critical, self.dt_critical_component = limits[reason], reason

    def __setstate__(self, state: dict) -> None:
        """A simulation pickled before ``dt`` was checked (a checkpoint of an older version)
        gets the attributes that check reads."""
        if "dt" in state:
            state["_dt"] = state.pop("dt")
            state.setdefault("allow_supercritical", False)
            state.setdefault("dt_critical_component", state.pop("_critical_reason", ""))
            state.setdefault("time_step_limits",
                             {state["dt_critical_component"]: state["dt_critical"]})
        self.__dict__.update(state)

    def add_block(self, block: BlockState, max_initial_overlap: float = 0.05) -> None:
        """Create the block in a running scene (the grains keep their contact history)."""
        if self.block is not None:
            raise ParameterError("this simulation already has a block")
        self._update_critical(self.law, block, f"the block (R = {block.radius:g} m, "
                                               f"{block.mass:g} kg)")
        before = self.energy().balance if self.ledger.start is not None else 0.0
        self.block = block
        self.forces.add_external(len(self.particles))
        self.neighbours.rebuild_block(self.particles, self.contacts, block)
        check_initial_overlap(self.particles, self.contacts, block, self.planes,
                              self.facet_walls, max_initial_overlap)
        self._contact_forces(0.0)
        self._kick(0.0)
        if self.ledger.start is not None:  # the block brings its own energy into the ledger
            self.ledger.start += self.energy().balance - before

    def apply(self, *operations: Operation) -> None:
        """Apply ``operations`` now, between runs (a scene's change of stage), in order, and
        refresh what depends on what they changed."""
        for op in operations:
            op.apply(self)
        self.refresh()

    def replace_grains(self, keep: np.ndarray, added: ParticleState) -> None:
        """Keep the grains of the rows where ``keep`` (n,) is true and add ``added`` (grains
        that break are replaced by their fragments). The added grains' ids must be new:
        every history is carried by ids, so that the kept grains keep theirs and the added
        ones start without any. The lists are rebuilt and the forces recomputed for the new
        grains (without a time increment), so that the step goes on from consistent forces;
        the critical step is recomputed (the caller sees to ``dt``: :attr:`dt_critical`)."""
        p, c = self.particles, self.contacts
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != (len(p),):
            raise ParameterError(f"keep must have shape ({len(p)},), got {keep.shape}")
        if np.isin(added.ids, p.ids[keep]).any():
            raise ParameterError("the added grains' ids must be new (they key the histories)")
        old_ids = p.ids.copy()
        self.particles = ParticleState.joined(p.subset(keep), added)
        self.particles.validate()
        n = len(self.particles)
        c.plane_shear = np.concatenate(
            [c.plane_shear[keep], np.zeros((len(added), len(self.planes), 3))])
        if self.forces.external:
            self.forces.ext_force, self.forces.ext_torque = np.zeros((n, 3)), np.zeros((n, 3))
        self._rebuild(old_ids)
        self._contact_forces(0.0)
        self._kick(0.0)
        self._update_critical(self.law, self.block, refuse=False)

    def refresh(self) -> None:
        """Re-read what the grains and components hold (masses, flags, the law's parameters,
        the planes). Called after rebuilds and after operations fire."""
        p = self.particles
        self.integrator.refresh(p)
        rotate = p.may_rotate()
        self.forces.refresh(rotate=rotate)
        self.contacts.fit_pair_force(rotate)

    def _rebuild(self, old_ids: np.ndarray | None = None) -> None:
        """Rebuild every neighbour list (grains are re-sorted: row-indexed caches follow);
        ``old_ids``: the ids the lists refer to, where grains came or went
        (:meth:`~rockimpact.dem.neighbours.NeighbourList.rebuild`)."""
        self.neighbours.rebuild(self.particles, self.contacts, self.facet_walls, self.block,
                                old_ids, self.forces.plane_geometry(), self.dt)
        self.refresh()

    # ------------------------------------------------------------------ the loop
    def run(self, until: Trigger | float, progress: bool | str = False,
            max_steps: int | None = None):
        """Run steps until ``until`` fires (a trigger, or a time [s]).

        ``progress``: a progress bar on stderr, labelled with the text given (or "DEM").
        ``max_steps`` bounds the run in any case. Returns ``self``.
        """
        if not isinstance(until, Trigger):
            until = At(seconds=float(until))
        if self.ledger.start is None:
            self.ledger.start = self.energy().balance
        bar = (ProgressBar(until, self, progress if isinstance(progress, str) else "DEM")
               if progress else None)
        start = _time.perf_counter()
        steps_done = 0
        try:
            while True:
                self._one_step()
                steps_done += 1
                snap = None
                t0 = _time.perf_counter()
                for rec in self.recorders:
                    if rec.trigger is None or rec.trigger(self):
                        snap = snap or self.snapshot()
                        rec.record(snap)
                self.phase_seconds["recorders"] += _time.perf_counter() - t0
                if bar is not None and steps_done % 50 == 0:
                    bar.update(self)
                if until(self) or (max_steps is not None and steps_done >= max_steps):
                    break
        except BaseException:  # Ctrl-C or an error: writers still close their files
            self.finish_recorders(strict=False)
            raise
        finally:
            self.wall_seconds += _time.perf_counter() - start
            if bar is not None:
                bar.close(self)
        self.finish_recorders()
        return self

    def finish_recorders(self, strict: bool = True) -> None:
        """Every recorder's ``finish``, as at the end of :meth:`run` (also for a run read
        from a checkpoint whose stop came at the checkpoint's step). Not ``strict`` (a run
        already stopped by an exception), a recorder that fails only warns, so that
        exception is the one raised."""
        try:
            snap = self.snapshot()
        except Exception as e:
            if strict:
                raise
            warnings.warn(f"no snapshot for the recorders' finish after the run stopped: {e}",
                          RuntimeWarning, stacklevel=3)
            return
        for rec in self.recorders:
            try:
                rec.finish(snap)
            except Exception as e:
                if strict:
                    raise
                warnings.warn(f"{type(rec).__name__}.finish failed after the run stopped: {e}",
                              RuntimeWarning, stacklevel=3)

    def _one_step(self) -> None:
        clock = _time.perf_counter
        spent = self.phase_seconds
        t0 = clock()
        fired = False
        for op in self.operations:
            if op.trigger is None or op.trigger(self):
                op.apply(self)
                fired = True
        if fired:
            self.refresh()
        dt = self.dt  # after the operations: one may have lowered it (breakage)
        t1 = clock()
        moved = self.integrator.first_half(dt, self.particles, self.contacts, self.block,
                                           self.facet_walls, self.step + 1)
        t2 = clock()
        if moved > 0.5 * self.skin:
            self._rebuild()
        elif self.block is not None and self.neighbours.block_moved_too_far(self.block):
            self.neighbours.rebuild_block(self.particles, self.contacts, self.block)
        self.integrator.predict_velocities = self.forces.dashpots
        if self.forces.dashpots:
            self.integrator.predict(dt, self.particles, self.block)
        t3 = clock()
        self._contact_forces(dt)
        t4 = clock()
        if self.coupler is not None:
            self.coupler.advance(dt)
        elif self.farfield is not None:
            self.farfield.advance(dt, _NO_LOADS)
        t5 = clock()
        self._kick(dt)
        t6 = clock()
        spent["operations"] += t1 - t0
        spent["drift"] += t2 - t1
        spent["neighbours"] += t3 - t2
        spent["contact_forces"] += t4 - t3
        spent["far_field"] += t5 - t4
        spent["gather_kick"] += t6 - t5
        self.step += 1
        self.time += dt

    def _contact_forces(self, dt: float) -> None:
        ef, ed, works = self.forces.compute(dt, self.particles, self.contacts, self.block,
                                            self.facet_walls,
                                            self.integrator.predicted(self.particles, self.block,
                                                                      dt))
        for work in works:
            self.ledger.book(wall_work=work)
        self.ledger.book(friction=ef, damping=ed)

    def _kick(self, dt: float) -> None:
        self.integrator.second_half(dt, self.particles, self.contacts, self.block, self.forces,
                                    self.ledger, self.step + 1)

    # ------------------------------------------------------------------ measures
    def snapshot(self) -> Snapshot:
        """Read-only views of the state now."""
        block = None if self.block is None else self.block.copy()
        far = None
        if self.farfield is not None:
            ff = self.farfield
            far = FarFieldFields(read_only(ff.node_displacement()), read_only(ff.node_velocity()),
                                 ff.energy())
        return Snapshot(self.time, self.step, self.dt, self.particles.view,
                        self.contacts.view, block, far, self.energy, self.coupled_energy)

    def elastic_energy(self) -> float:
        """Elastic energy stored in every contact now [J]."""
        return self.forces.elastic_energy(self.particles, self.contacts, self.block,
                                          self.facet_walls)

    def energy(self) -> EnergyBudget:
        """The energy ledger now (grains and block) [J]."""
        return self.ledger.budget(self.particles, self.block, self.gravity,
                                  self.elastic_energy())

    def coupled_energy(self) -> CoupledEnergy:
        """The ledger of grains, block and far field now [J] (zero far-field parts without
        one)."""
        ff = self.farfield
        return CoupledEnergy.of(self.energy(), ff.energy() if ff is not None else None,
                                self.coupler.work_sent if self.coupler is not None else 0.0)

    def report(self) -> dict:
        """A summary of the set-up: sizes, time steps, backend, threading."""
        info = {
            "n_grains": len(self.particles),
            "n_pairs": self.contacts.n_pairs,
            "dt": self.dt,
            "dt_critical": self.dt_critical,
            "dt_over_critical": self.dt / self.dt_critical,
            "dt_critical_component": self.dt_critical_component,
            "time_step_limits": dict(self.time_step_limits),
            "skin": self.skin,
            "fast_skin": self.neighbours.fast_skin,
            "fast_skin_steps": self.neighbours.fast_skin_steps,
            "law": str(self.law),
            "backend": self.backend,
            "rebuilds": self.neighbours.rebuilds,
            "steps": self.step,
            "time": self.time,
            "seconds": self.wall_seconds,
            "phase_seconds": dict(self.phase_seconds),
        }
        if self.backend == "numba":
            from .parallel import threading_report

            info.update(threading_report())
        return info
