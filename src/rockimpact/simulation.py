"""Simulation: owns the state, the clock and the components, and runs the phase loop."""

from __future__ import annotations

import math
import time as _time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .dem import kernels as numba_kernels
from .dem import reference as numpy_kernels
from .dem.contact import LinearCoulomb
from .dem.neighbours import NeighbourList
from .dem.reference import elastic_energy as _elastic_energy
from .dem.walls import FacetWall, Plane
from .errors import NonFiniteError, ParameterError, TimeStepError, check_positive
from .roles import ContactLaw, Coupler, FarField, InterfaceLoads, Operation, Recorder
from .state import FIXED, NO_ROTATION, BlockState, ContactState, ParticleState, read_only
from .triggers import At, Trigger

BACKENDS = {"numba": numba_kernels, "numpy": numpy_kernels}


@dataclass
class EnergyBudget:
    """The energy ledger of the grains and the block [J].

    ``balance`` = kinetic + rotational + elastic + potential + friction + damping
    - wall_work; it stays at its initial value in an exact integration, and ``error`` is
    its drift since the start of the first run. ``wall_work`` is the work done on the
    grains by moving facet walls and by grains of prescribed motion (``FIXED``), whose
    own kinetic and potential energy is left out.
    """

    kinetic: float
    rotational: float
    elastic: float
    potential: float
    friction: float
    damping: float
    wall_work: float
    error: float = 0.0

    @property
    def balance(self) -> float:
        return (self.kinetic + self.rotational + self.elastic + self.potential + self.friction
                + self.damping - self.wall_work)


@dataclass
class Snapshot:
    """What recorders see: read-only views of the state at the end of a step.

    Attributes
    ----------
    time : float
        [s]
    step : int
    dt : float
        [s]
    particles : ParticleState
        Read-only views.
    block : BlockState or None
        A copy.
    """

    time: float
    step: int
    dt: float
    particles: ParticleState
    block: BlockState | None
    _sim: "Simulation" = field(repr=False)

    @property
    def farfield(self):
        """The far field (its fields are read, not written, by recorders)."""
        return self._sim.farfield

    def energy(self) -> EnergyBudget:
        return self._sim.energy()


def _time_limit(trigger) -> float | None:
    """The earliest At(seconds=) that can end a run of ``trigger``, if any."""
    if isinstance(trigger, At):
        return trigger.seconds
    limits = [_time_limit(t) for t in (getattr(trigger, "a", None), getattr(trigger, "b", None))
              if t is not None]
    limits = [t for t in limits if t is not None]
    return min(limits) if limits else None


class _Progress:
    """A tqdm bar on stderr, in simulated milliseconds when the run has a time limit."""

    def __init__(self, until, sim):
        from tqdm import tqdm

        self.start = sim.time
        self.end = _time_limit(until)
        if self.end is not None:
            self.bar = tqdm(total=round((self.end - sim.time) * 1e3, 3), unit="ms", desc="DEM",
                            bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} ms [{elapsed}<{remaining}]")
        else:
            self.bar = tqdm(unit="step", desc="DEM")
        self.step0 = sim.step

    def update(self, sim):
        if self.end is not None:
            self.bar.n = round(min(sim.time, self.end) - self.start, 6) * 1e3
        else:
            self.bar.n = sim.step - self.step0
        self.bar.refresh()

    def close(self, sim):
        self.update(sim)
        self.bar.close()


class Simulation:
    """A DEM scene and its run.

    Parameters
    ----------
    particles : ParticleState
        The grains (changed in place; re-sorted in space at neighbour rebuilds).
    law : ContactLaw
        Contact law of every contact (grain-grain, grain-wall, grain-block).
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
    max_initial_overlap : float
        Largest overlap allowed at the start, as a fraction of the smaller radius [-].
    allow_supercritical : bool
        Accept ``dt`` above the critical step (stability studies only).
    backend : {"numba", "numpy"}
        Compiled kernels or their NumPy reference.
    farfield, coupler : optional
        The elastic far field and its coupler (issue of the coupled impact).
    operations, recorders : lists
        Components fired on their triggers.

    Notes
    -----
    The phase loop of one step (velocity Verlet, everything synchronised at the step's
    end)::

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
    phases. The tangential spring of a contact grows by v_t(t + dt/2) dt, which is exactly
    the relative displacement of the drift, so the spring and the motion stay
    synchronised at every size ratio (Vyas et al. 2025, Comput. Phys. Commun. 310, 109524).
    """

    def __init__(self, particles: ParticleState, law: ContactLaw | None = None,
                 planes: list[Plane] | None = None, facet_walls: list[FacetWall] | None = None,
                 block: BlockState | None = None, gravity=(0.0, 0.0, -9.81),
                 dt: float | None = None, safety: float = 0.1, skin: float | None = None,
                 block_skin: float | None = None, max_initial_overlap: float = 0.05,
                 allow_supercritical: bool = False, backend: str = "numba",
                 farfield: FarField | None = None,
                 coupler: Coupler | None = None, operations: list[Operation] | None = None,
                 recorders: list[Recorder] | None = None):
        if backend not in BACKENDS:
            raise ParameterError(f"backend must be one of {sorted(BACKENDS)}, got {backend!r}")
        particles.validate()
        self.particles = particles
        self.law = law if law is not None else LinearCoulomb(kn_over_d=90e6)
        self.planes = list(planes or [])
        self.facet_walls = list(facet_walls or [])
        for wall in getattr(coupler, "walls", []):  # the coupler's interface is a wall too
            if not any(wall is w for w in self.facet_walls):
                self.facet_walls.append(wall)
        self.block = block
        self.gravity = np.asarray(gravity, dtype=np.float64)
        if self.gravity.shape != (3,) or not np.isfinite(self.gravity).all():
            raise ParameterError(f"gravity must be a finite 3-vector [m/s2], got {gravity!r}")
        self.backend = backend
        self.kernels = BACKENDS[backend]
        self.farfield, self.coupler = farfield, coupler
        self.operations = list(operations or [])
        self.recorders = list(recorders or [])
        self.time = 0.0
        self.step = 0
        self.friction_energy = 0.0
        self.damping_energy = 0.0
        self.wall_work = 0.0
        self._energy0: float | None = None
        self.wall_seconds = 0.0
        self._has_ext = block is not None or bool(self.facet_walls)
        # loads of the block and the facets on the grains, consumed by the gather
        rows = len(particles) if self._has_ext else 1
        self._ext_force, self._ext_torque = np.zeros((rows, 3)), np.zeros((rows, 3))
        self._block_out = np.zeros(6)
        self._fixed_power = 0.0
        self.refresh()

        self.dt_critical = self._critical_time_step()
        if dt is None:
            check_positive("safety", safety, "-")
            dt = safety * self.dt_critical
        check_positive("dt", dt, "s")
        if dt > self.dt_critical and not allow_supercritical:
            raise TimeStepError(
                f"dt = {dt:.4g} s exceeds the critical time step {self.dt_critical:.4g} s "
                f"({self._critical_reason}); use dt <= {self.dt_critical:.4g} s")
        self.dt = float(dt)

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
        self.neighbours = NeighbourList(self.skin, block_skin, self.kernels)
        self.contacts = ContactState(plane_shear=np.zeros((n, len(self.planes), 3)))
        self._rebuild()
        self._check_initial_overlap(max_initial_overlap)
        # velocity Verlet starts from the forces of the initial state
        self._contact_forces(0.0)
        self._gather_kick(0.0)

    # ------------------------------------------------------------------ set-up
    def add_block(self, block: BlockState, max_initial_overlap: float = 0.05) -> None:
        """Create the block in a running scene (the grains keep their contact history)."""
        if self.block is not None:
            raise ParameterError("this simulation already has a block")
        before = self.energy().balance if self._energy0 is not None else 0.0
        self.block = block
        if not self._has_ext:
            self._has_ext = True
            self._ext_force = np.zeros((len(self.particles), 3))
            self._ext_torque = np.zeros((len(self.particles), 3))
        self.neighbours.rebuild_block(self.particles, self.contacts, block)
        self._check_initial_overlap(max_initial_overlap)
        self._contact_forces(0.0)
        self._gather_kick(0.0)
        if self._energy0 is not None:  # the block brings its own energy into the ledger
            self._energy0 += self.energy().balance - before

    def refresh(self) -> None:
        """Re-read the components' parameters (law, planes, masses, flags). Called after
        operations fire, so an operation may change the law or the grains' properties."""
        p = self.particles
        self._P_grain = self.law.kernel_parameters("grain")
        self._P_rigid = self.law.kernel_parameters("rigid")
        self._plane_point = np.array([q.point for q in self.planes]).reshape(-1, 3)
        self._plane_normal = np.array([q.normal for q in self.planes]).reshape(-1, 3)
        self._inv_mass = 1.0 / p.mass
        self._inv_inertia = 1.0 / p.inertia
        self._rotate = bool(np.any((p.flags & NO_ROTATION) == 0))
        self._fixed = np.flatnonzero(p.flags & FIXED)

    def _rebuild(self) -> None:
        """Rebuild every neighbour list (grains are re-sorted: row-indexed caches follow)."""
        self.neighbours.rebuild(self.particles, self.contacts, self.facet_walls, self.block)
        self.refresh()

    def _critical_time_step(self) -> float:
        p = self.particles
        candidates = []
        if len(p):
            i = int(np.argmin(p.mass))
            candidates.append((self.law.critical_time_step(float(p.radius[i]), float(p.mass[i])),
                               "lightest grain"))
        if self.farfield is not None:
            k = getattr(self.coupler, "subcycle", 1)  # the far field steps k dt at a time
            candidates.append((self.farfield.stable_time_step() / k, "far field"))
        if not candidates:
            raise ParameterError("a simulation needs grains or a far field")
        dt, self._critical_reason = min(candidates)
        return float(dt)

    def _check_initial_overlap(self, limit: float) -> None:
        p, c, b = self.particles, self.contacts, self.block
        if b is not None and c.block_grains.size:
            g = c.block_grains
            over = p.radius[g] + b.radius - np.linalg.norm(p.position[g] - b.position, axis=1)
            worst = int(np.argmax(over / p.radius[g]))
            if over[worst] > limit * p.radius[g][worst]:
                raise ParameterError(
                    f"the block overlaps grain {p.ids[g[worst]]} by {over[worst]:.4g} m = "
                    f"{over[worst] / p.radius[g][worst]:.3g} of its radius at the start "
                    f"(max_initial_overlap = {limit:g} [-])")
        for k, plane in enumerate(self.planes):
            dist = (p.position - plane.point) @ plane.normal
            worst = int(np.argmin(dist / p.radius)) if len(p) else 0
            if len(p) and dist[worst] < (1.0 - limit) * p.radius[worst]:
                raise ParameterError(
                    f"grain {p.ids[worst]} starts {'behind' if dist[worst] < 0 else 'into'} "
                    f"plane {k}: its centre is {dist[worst]:.4g} m from it, radius "
                    f"{p.radius[worst]:.4g} m (max_initial_overlap = {limit:g} [-])")
        for k, (wall, fc) in enumerate(zip(self.facet_walls, c.facets)):
            if fc.grain.size:
                _, _, _, d, touching = numpy_kernels.facet_geometry(
                    p.position, p.radius, fc.grain, fc.facet, wall.vertices, wall.triangles)
                over = np.where(touching, p.radius[fc.grain] - d, 0.0) / p.radius[fc.grain]
                worst = int(np.argmax(over))
                if over[worst] > limit:
                    raise ParameterError(
                        f"grain {p.ids[fc.grain[worst]]} overlaps facet wall {k} by "
                        f"{over[worst]:.3g} of its radius at the start "
                        f"(max_initial_overlap = {limit:g} [-])")
        if c.n_pairs == 0:
            return
        rows = c.pair_rows()
        d = np.linalg.norm(p.position[c.partners] - p.position[rows], axis=1)
        r_small = np.minimum(p.radius[rows], p.radius[c.partners])
        ratio = (p.radius[rows] + p.radius[c.partners] - d) / r_small
        worst = int(np.argmax(ratio))
        if ratio[worst] > limit:
            raise ParameterError(
                f"grains {p.ids[rows[worst]]} and {p.ids[c.partners[worst]]} overlap by "
                f"{ratio[worst] * r_small[worst]:.4g} m = {ratio[worst]:.3g} of the smaller "
                f"radius at the start (max_initial_overlap = {limit:g} [-])")

    # ------------------------------------------------------------------ the loop
    def run(self, until: Trigger | float, progress: bool = False, max_steps: int | None = None):
        """Run steps until ``until`` fires (a trigger, or a time [s]).

        ``max_steps`` bounds the run in any case. Returns ``self``.
        """
        if not isinstance(until, Trigger):
            until = At(seconds=float(until))
        if self._energy0 is None:
            self._energy0 = self.energy().balance
        bar = _Progress(until, self) if progress else None
        start = _time.perf_counter()
        steps_done = 0
        try:
            while True:
                self._one_step()
                steps_done += 1
                snap = None
                for rec in self.recorders:
                    if rec.trigger is None or rec.trigger(self):
                        snap = snap or self.snapshot()
                        rec.record(snap)
                if bar is not None and steps_done % 50 == 0:
                    bar.update(self)
                if until(self) or (max_steps is not None and steps_done >= max_steps):
                    break
        except BaseException:  # Ctrl-C or an error: writers still close their files
            self._finish_recorders(strict=False)
            raise
        finally:
            self.wall_seconds += _time.perf_counter() - start
            if bar is not None:
                bar.close(self)
        self._finish_recorders()
        return self

    def _finish_recorders(self, strict: bool = True) -> None:
        """Every recorder's ``finish``. Not ``strict`` (a run already stopped by an
        exception), a recorder that fails only warns, so that exception is the one raised."""
        snap = self.snapshot()
        for rec in self.recorders:
            try:
                rec.finish(snap)
            except Exception as e:
                if strict:
                    raise
                warnings.warn(f"{type(rec).__name__}.finish failed after the run stopped: {e}",
                              RuntimeWarning, stacklevel=3)

    def _one_step(self) -> None:
        dt = self.dt
        fired = False
        for op in self.operations:
            if op.trigger is None or op.trigger(self):
                op.apply(self)
                fired = True
        if fired:
            self.refresh()
        self._drift(dt)
        self._contact_forces(dt)
        if self.coupler is not None:
            self.coupler.advance(self, dt)
        elif self.farfield is not None:
            self.farfield.advance(dt, InterfaceLoads(np.zeros(0, dtype=np.int64), np.zeros((0, 3))))
        self._gather_kick(dt)
        self.step += 1
        self.time += dt

    def _drift(self, dt: float) -> None:
        """First half-kick and drift of grains, block and facets; rebuild lists if needed."""
        k, p, c, b = self.kernels, self.particles, self.contacts, self.block
        dmax2, check = k.drift(p.position, p.velocity, p.angular_velocity, p.force, p.torque,
                               self._inv_mass, self._inv_inertia, p.flags,
                               c.reference_position, dt)
        if not math.isfinite(check):
            self._raise_non_finite()
        wall_disp = max([wall.advance(dt) for wall in self.facet_walls], default=0.0)
        if b is not None:
            b.velocity += 0.5 * dt * (b.force / b.mass + self.gravity)
            b.angular_velocity += 0.5 * dt * b.torque / b.inertia
            b.position += dt * b.velocity
            b.rotation += dt * b.angular_velocity
        if math.sqrt(dmax2) > 0.5 * self.skin or wall_disp > 0.5 * self.skin:
            self._rebuild()
        elif b is not None and self.neighbours.block_moved_too_far(b):
            self.neighbours.rebuild_block(p, c, b)

    def _contact_forces(self, dt: float) -> None:
        """Grain-grain, block and facet contacts at the drifted positions (dt = 0: forces
        only, histories kept)."""
        k, p, c, b = self.kernels, self.particles, self.contacts, self.block
        ef, ed = k.pair_forces(p.position, p.velocity, p.angular_velocity, p.radius, p.mass,
                               c.offsets, c.partners, c.shear, c.pair_force, c.active,
                               p.force, p.torque, self._P_grain, dt, self._rotate)
        if b is not None:
            bf, bd = k.block_forces(p.position, p.velocity, p.angular_velocity, p.radius, p.mass,
                                    c.block_grains, c.block_shear, b.position, b.velocity,
                                    b.angular_velocity, b.radius, b.mass, self._P_rigid, dt,
                                    self._ext_force, self._ext_torque, self._rotate,
                                    self._block_out)
            ef += bf
            ed += bd
        for wall, fc in zip(self.facet_walls, c.facets):
            wall.vertex_force[...] = 0.0
            wf, wd, power = k.facet_forces(p.position, p.velocity, p.angular_velocity, p.radius,
                                           p.mass, fc.grain, fc.facet, fc.shear, wall.vertices,
                                           wall.vertex_velocity, wall.triangles, self._P_rigid,
                                           dt, self._ext_force, self._ext_torque,
                                           wall.vertex_force, self._rotate)
            ef += wf
            ed += wd
            self.wall_work += wall.book_work(power, dt)
        self.friction_energy += ef
        self.damping_energy += ed

    def _gather_kick(self, dt: float) -> None:
        """Resultants and the second half-kick of grains and block."""
        k, p, c, b = self.kernels, self.particles, self.contacts, self.block
        ef, ed, check = k.gather_kick(p.velocity, p.angular_velocity, p.position, p.radius,
                                      p.mass, self._inv_mass, self._inv_inertia, p.flags,
                                      p.force, p.torque, c.t_offsets, c.t_pairs, c.pair_force,
                                      self._plane_point, self._plane_normal, c.plane_shear,
                                      self._P_rigid, self._ext_force, self._ext_torque,
                                      self._has_ext, self.gravity, dt, self._rotate)
        if not math.isfinite(check):
            self._raise_non_finite()
        self.friction_energy += ef
        self.damping_energy += ed
        if self._fixed.size:
            self._book_fixed_grains(dt)
        if b is not None:
            b.force[...] = self._block_out[0:3]
            b.torque[...] = self._block_out[3:6]
            b.velocity += 0.5 * dt * (b.force / b.mass + self.gravity)
            b.angular_velocity += 0.5 * dt * b.torque / b.inertia
            if not (np.isfinite(b.velocity).all() and np.isfinite(b.position).all()):
                raise NonFiniteError(f"step {self.step + 1}: block velocity {b.velocity} m/s or "
                                     f"position {b.position} m is not finite")

    def _book_fixed_grains(self, dt: float) -> None:
        """Grains of prescribed motion act like moving walls: the power they deliver to the
        rest, -(contact force on them) . v, integrated by the trapezoidal rule."""
        p = self.particles
        power = self.kernels.fixed_power(self._fixed, p.force, p.torque, p.mass, p.velocity,
                                         p.angular_velocity, self.gravity)
        self.wall_work += 0.5 * (self._fixed_power + power) * dt
        self._fixed_power = power

    def _raise_non_finite(self) -> None:
        p = self.particles
        for name, arr, unit in (("force", p.force, "N"), ("torque", p.torque, "N m"),
                                ("velocity", p.velocity, "m/s"), ("position", p.position, "m"),
                                ("angular_velocity", p.angular_velocity, "rad/s")):
            bad = ~np.isfinite(arr).all(axis=1)
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                raise NonFiniteError(
                    f"step {self.step + 1}: {name} of grain {p.ids[row]} (row {row}) is not "
                    f"finite: {arr[row]} [{unit}]; the run is stopped")
        raise NonFiniteError(f"step {self.step + 1}: a non-finite value appeared")

    # ------------------------------------------------------------------ measures
    def snapshot(self) -> Snapshot:
        """Read-only views of the state now."""
        p = self.particles
        views = ParticleState(**{name: read_only(getattr(p, name)) for name in p.__dataclass_fields__})
        block = None
        if self.block is not None:
            b = self.block
            block = BlockState(b.position.copy(), b.velocity.copy(), b.radius, b.mass, b.inertia,
                               b.angular_velocity.copy(), b.rotation.copy(), b.force.copy(),
                               b.torque.copy())
        return Snapshot(self.time, self.step, self.dt, views, block, self)

    def elastic_energy(self) -> float:
        """Elastic energy stored in every contact now [J]."""
        p, c = self.particles, self.contacts
        e = self.kernels.pair_elastic_energy(p.position, p.radius, c.offsets, c.partners,
                                             c.shear, self._P_grain)
        for w in range(len(self.planes)):
            dist = (p.position - self._plane_point[w]) @ self._plane_normal[w]
            e += _elastic_energy(p.radius - dist, c.plane_shear[:, w], p.radius, self._P_rigid)
        b = self.block
        if b is not None and c.block_grains.size:
            g = c.block_grains
            delta = p.radius[g] + b.radius - np.linalg.norm(p.position[g] - b.position, axis=1)
            e += _elastic_energy(delta, c.block_shear, p.radius[g] * b.radius / (p.radius[g] + b.radius),
                                 self._P_grain)
        for wall, fc in zip(self.facet_walls, c.facets):
            if fc.grain.size:
                _, _, _, d, touching = numpy_kernels.facet_geometry(
                    p.position, p.radius, fc.grain, fc.facet, wall.vertices, wall.triangles)
                delta = np.where(touching, p.radius[fc.grain] - d, 0.0)
                e += _elastic_energy(delta, fc.shear, p.radius[fc.grain], self._P_rigid)
        return float(e)

    def energy(self) -> EnergyBudget:
        """The energy ledger now (grains and block) [J]."""
        p = self.particles
        free = (p.flags & FIXED) == 0  # grains of prescribed motion are drivers, booked as work
        kin = 0.5 * float(np.sum(p.mass[free] * np.sum(p.velocity[free] ** 2, axis=1)))
        rot = 0.5 * float(np.sum(p.inertia[free] * np.sum(p.angular_velocity[free] ** 2, axis=1)))
        pot = -float(np.sum(p.mass[free] * (p.position[free] @ self.gravity)))
        b = self.block
        if b is not None:
            kin += 0.5 * b.mass * float(b.velocity @ b.velocity)
            rot += 0.5 * b.inertia * float(b.angular_velocity @ b.angular_velocity)
            pot -= b.mass * float(b.position @ self.gravity)
        budget = EnergyBudget(kin, rot, self.elastic_energy(), pot, self.friction_energy,
                              self.damping_energy, self.wall_work)
        if self._energy0 is not None:
            budget.error = budget.balance - self._energy0
        return budget

    def report(self) -> dict:
        """A summary of the set-up: sizes, time steps, backend, threading."""
        info = {
            "n_grains": len(self.particles),
            "n_pairs": self.contacts.n_pairs,
            "dt": self.dt,
            "dt_critical": self.dt_critical,
            "dt_over_critical": self.dt / self.dt_critical,
            "skin": self.skin,
            "law": str(self.law),
            "backend": self.backend,
            "rebuilds": self.neighbours.rebuilds,
            "steps": self.step,
            "time": self.time,
            "seconds": self.wall_seconds,
        }
        if self.backend == "numba":
            from .parallel import threading_report

            info.update(threading_report())
        return info
