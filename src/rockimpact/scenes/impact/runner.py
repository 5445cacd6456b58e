"""The impact run: the recorders of the paper's measurements, the run until the block has
left the soil, and what it reports (the shared :class:`~rockimpact.summary.ImpactSummary`
beside the run's own facts)."""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from ...dem.block import rebounded
from ...measure.guard import EnergyGuard
from ...measure.field import SectionGrid
from ...measure.recorders import (
    BlockRecorder, CoupledEnergyRecorder, ProbeRecorder, VelocityFieldRecorder,
)
from ...summary import ImpactSummary
from ...triggers import At, Every, When
from .quality import quality_report
from .scene import ImpactScene
from .stages import Prepared, breakage_of, prepare

#: The paper's measurement spheres (Sect. 4): radius 10 D50, centres at z/R = -1.33 below
#: the impact point and x/R = 0, 1.11, 2.22, 3.33; the coordination probe at z/R = -1.78.
PROBES_X_OVER_R = (0.0, 1.11, 2.22, 3.33)
PROBES_Z_OVER_R = -1.33
COORDINATION_Z_OVER_R = -1.78


@dataclass
class ImpactRun:
    """A finished (or interrupted) coupled impact.

    Attributes
    ----------
    prepared : Prepared
        The stages' simulation and reports.
    tables : dict of Table
        "block" (every step), "energy" and "probes"; "field" (the velocity field of the
        section y = 0) if the scene asks for it, "grading" if the grains break.
    summary : ImpactSummary
        The block's response.
    report : dict
        The run's own facts: its size and time step, run time, steps and simulated time of
        the impact, whether it was interrupted, the energy split at the end, the
        impedances, the stratum and the stages, Labiouse's plate-load modulus of the peak.
    interrupted : bool
    """

    prepared: Prepared
    tables: dict
    summary: ImpactSummary
    report: dict
    interrupted: bool = False


def probe_centres(scene: ImpactScene, surface: float) -> np.ndarray:
    """The paper's measurement spheres that fit in the DEM box, and the coordination probe
    (last) [m]."""
    R = scene.block_radius
    radius = probe_radius(scene)
    xs = [x for x in PROBES_X_OVER_R if x * R + radius <= 0.5 * scene.dem_width]
    centres = [(x * R, 0.0, surface + PROBES_Z_OVER_R * R) for x in xs]
    centres.append((0.0, 0.0, surface + COORDINATION_Z_OVER_R * R))
    return np.array(centres)


def probe_radius(scene: ImpactScene) -> float:
    """10 D50, or less where the DEM box is too small for it [m]."""
    return min(10.0 * scene.d50, 0.25 * scene.dem_width, 0.3 * scene.dem_depth)


#: The velocity field's cells: squares of this many D50 in the section y = 0, over the slab
#: ``|y|`` < one cell (about 11 grains a full cell in the demo's strata).
FIELD_CELL_D50 = 1.5


def field_grid(scene: ImpactScene) -> SectionGrid:
    """The cells of the velocity field: the DEM box's x-z section (its top at z = 0), from
    its floor to two cells above its top (grains thrown up), the same for every packing."""
    cell = FIELD_CELL_D50 * scene.d50
    half = 0.5 * scene.dem_width
    return SectionGrid.covering((-half, half), (-scene.dem_depth, 2 * cell), cell,
                                half_width=cell)


@dataclass
class ImpactStart:
    """What the impact's report counts from: the simulation's state at the launch, the
    impact's recorders and its stop criterion (a checkpoint keeps it with the run)."""

    block: BlockRecorder
    energy: CoupledEnergyRecorder
    probes: ProbeRecorder
    until: object
    e_start: float
    position0: np.ndarray
    v0: np.ndarray
    step0: int
    t_start: float
    phases0: dict
    rebuilds0: int
    field: VelocityFieldRecorder | None = None  # last, with a default: older checkpoints


#: The coupled ledger's gain that stops an impact as unstable, as a fraction of the block's
#: kinetic energy at impact [-]: every run of the paper's campaigns and of the demo's
#: accuracy map lost at most 0.3 % at the default step, and past the critical one the runs
#: within 5 % moved by -3.5 to +1.3 % (``benchmarks/impact_stability.py``)
ENERGY_GUARD_LIMIT = 0.05


def run(scene: ImpactScene, progress: bool = False, backend: str = "numba",
        prepared: Prepared | None = None, checkpoints=None,
        reuse_equilibrium: bool = True) -> ImpactRun:
    """Prepare (stages i-v) and run the impact until the block leaves the soil or
    ``max_time``. A KeyboardInterrupt ends the run early, with what was recorded.
    ``checkpoints`` (:class:`~rockimpact.io.checkpoint.Checkpoints`) writes the whole state
    as it goes, stage iii included; :func:`resume` goes on from it. ``reuse_equilibrium``:
    start from the end of stage iii that a run of the same settings kept (:func:`prepare`)."""
    prepared = prepared or prepare(scene, progress, backend, checkpoints=checkpoints,
                                   reuse_equilibrium=reuse_equilibrium)
    return _impact(prepared, start_impact(prepared), progress, checkpoints)


def start_impact(prepared: Prepared) -> ImpactStart:
    """The impact's recorders on the simulation just launched, and what its report counts
    from."""
    sim, scene = prepared.sim, prepared.scene
    surface = sim.block.position[2] - scene.block_radius
    block = BlockRecorder(Every())
    energy = CoupledEnergyRecorder(Every(steps=scene.sample_every))
    probes = ProbeRecorder(probe_centres(scene, surface), probe_radius(scene),
                           Every(steps=scene.sample_every))
    now = sim.snapshot()
    e_in = 0.5 * sim.block.mass * float(sim.block.velocity @ sim.block.velocity)
    guard = EnergyGuard(now, e_in, ENERGY_GUARD_LIMIT, Every(steps=scene.sample_every),
                        context=f"; dt = {sim.dt:.4g} s is {sim.dt / sim.dt_critical:.3g} of "
                                f"the coupled critical step ({sim.dt_critical_component})")
    sim.recorders += [block, energy, probes, guard]
    field = None
    if scene.field_every:
        field = VelocityFieldRecorder(field_grid(scene),
                                      Every(seconds=scene.field_every, start=sim.time))
        sim.recorders.append(field)
    return ImpactStart(block, energy, probes,
                       until=When(rebounded) | At(seconds=sim.time + scene.max_time),
                       field=field,
                       e_start=guard.start_total, position0=sim.block.position.copy(),
                       v0=sim.block.velocity.copy(), step0=sim.step, t_start=sim.time,
                       phases0=dict(sim.phase_seconds), rebuilds0=sim.neighbours.rebuilds)


def resume(checkpoint, progress: bool = False, checkpoints=None) -> ImpactRun:
    """Go on with the run of ``checkpoint`` (its path, or the (state, attrs) that
    :func:`~rockimpact.io.checkpoint.read_checkpoint` read from it; in stage iii or in the
    impact) to its end: the result of the uninterrupted run, bit for bit on the same
    machine, backend and thread count. ``checkpoints`` writes further checkpoints."""
    from ...io.checkpoint import (drop_checkpointers, read_checkpoint,
                                  warn_if_not_bit_for_bit)
    from .stages import settle

    state, attrs = (checkpoint if isinstance(checkpoint, tuple)
                    else read_checkpoint(checkpoint))
    warn_if_not_bit_for_bit(attrs)
    prepared = state["prepared"]
    drop_checkpointers(prepared.sim)
    step = prepared.sim.step
    if state["phase"] == "equilibrium":
        settle(prepared, state["until"], progress, checkpoints, resumed=True)
        return _impact(prepared, start_impact(prepared), progress, checkpoints,
                       restarted_at=step)
    return _impact(prepared, state["impact_start"], progress, checkpoints, resumed=True,
                   restarted_at=step)


def _impact(prepared: Prepared, start: ImpactStart, progress: bool, checkpoints,
            resumed: bool = False, restarted_at: int = -1) -> ImpactRun:
    """Run the impact from where the simulation stands (``resumed``: read from a checkpoint
    written after a step, before its stop was asked) and report it (``restarted_at``: the
    step of the checkpoint the run went on from, -1 for none)."""
    from ...io.checkpoint import checkpointing

    sim, scene = prepared.sim, prepared.scene
    step_here = sim.step
    interrupted = False
    t0 = _time.perf_counter()
    try:
        if resumed and start.until(sim):  # it stopped at the checkpoint's step
            sim.finish_recorders()
        else:
            context = {"phase": "impact", "prepared": prepared, "impact_start": start}
            with checkpointing(sim, checkpoints, context, scene.to_toml(), scene.seed):
                sim.run(until=start.until, progress="impact" if progress else False)
    except KeyboardInterrupt:  # the recorders have finished: their files are closed
        interrupted = True
    tables = {"block": start.block.table, "energy": start.energy.table,
              "probes": start.probes.table}
    if start.field is not None:
        tables["field"] = start.field.table
    breakage = breakage_of(sim)
    if breakage is not None:  # the grain-size curves before and after
        tables["grading"] = breakage.grading_table(sim.particles)
    energy = start.energy.table
    last = {c: float(energy[c][-1]) for c in energy.columns} if len(energy) else {}
    e_in = 0.5 * sim.block.mass * float(start.v0 @ start.v0)
    summary = ImpactSummary.from_block_table(
        start.block.table, start.position0, start.v0, sim.block.velocity,
        (last["total"] - start.e_start) / e_in if last else 0.0, sim.dt, sim.block.mass,
        sim.block.radius)
    peak_az = float(np.max(start.block.table["az"])) if len(start.block.table) else 0.0
    report = run_report(prepared, peak_az, last)
    seconds, steps = _time.perf_counter() - t0, sim.step - start.step0
    report.update({"seconds": seconds, "interrupted": interrupted, "steps": steps,
                   "impact_time": sim.time - start.t_start,
                   # at max_time still touched: u_z,max is then the deepest point of the
                   # whole run, which may hold a later sinking
                   "left_the_grains": bool(rebounded(sim)),
                   "psteps_per_s": (len(sim.particles) * (sim.step - step_here) / seconds
                                    if seconds else 0.0),
                   "rebuilds": sim.neighbours.rebuilds - start.rebuilds0,
                   "restarted_at_step": restarted_at,
                   "phase_seconds": {k: v - start.phases0[k]
                                     for k, v in sim.phase_seconds.items()}})
    return ImpactRun(prepared, tables, summary, report, interrupted)


#: Units of the run report's entries, by flattened key ("stratum.k0"); "*" matches any
#: name (fnmatch), the first match wins.
REPORT_UNITS = {
    "labiouse_me": "Pa", "n_grains": "-", "dt": "s", "dt_critical": "s",
    "dt_critical_component": "", "seconds": "s", "steps": "-",
    "impact_time": "s", "interrupted": "", "left_the_grains": "", "farfield": "",
    "impedance_choice": "",
    "stratum_p_wave_speed": "m/s", "stratum_density": "kg/m3", "farfield_p_wave_speed": "m/s",
    "farfield_density": "kg/m3", "farfield_young": "Pa", "farfield_elements": "-",
    "energy.*": "J", "stratum.density": "kg/m3", "stratum.d??": "m", "stratum.source": "",
    "stratum.cache_key": "", "stratum.*": "-", "stages.*_seconds": "s",
    "stages.*_kinetic*": "J", "stages.equilibrium_steps": "-", "stages.stratum_cached": "",
    "stages.equilibrium_cached": "", "stages.equilibrium_kept": "", "stages.equilibrium_key": "",
    "stages.equilibrium_seconds_computed": "s",
    "psteps_per_s": "1/s", "rebuilds": "-", "fast_skin": "-", "phase_seconds.*": "s",
    "restarted_at_step": "-",
    "breakage.d??_*": "m", "breakage.comminution_limit": "m", "breakage.mass_lost": "kg",
    "breakage.*_energy": "J", "breakage.*": "-", "quality": "", "quality_error": "",
}


def report_units(keys) -> dict:
    """The unit of each flattened report key (see :data:`REPORT_UNITS`; "?" if unknown)."""
    import fnmatch

    def unit(key):
        return next((u for pattern, u in REPORT_UNITS.items()
                     if fnmatch.fnmatchcase(key, pattern)), "?")

    return {k: unit(k) for k in keys}


def run_report(prepared: Prepared, peak_az: float, last_energy: dict) -> dict:
    """The run's facts beside its summary: Labiouse's plate-load modulus of the peak
    deceleration ``peak_az`` [m/s2], the energy split at the end [J], the size and step,
    the far field and the impedances, the stratum and the stages."""
    from ...macro.sweep import labiouse_modulus

    sim, scene = prepared.sim, prepared.scene
    b = sim.block
    out = {
        "labiouse_me": labiouse_modulus(b.mass * peak_az, scene.height, b.mass, b.radius),
        "energy": {k: v for k, v in last_energy.items() if k != "t"},
        "n_grains": len(sim.particles), "dt": sim.dt, "dt_critical": sim.dt_critical,
        "dt_critical_component": sim.dt_critical_component,
        "fast_skin": sim.neighbours.fast_skin,
        "farfield": scene.farfield, "impedance_choice": scene.impedance,
        "stratum": prepared.stratum, "stages": prepared.stages,
        **prepared.impedance, **quality_report(scene),
    }
    if prepared.staged:  # an elastic continuum of this material
        m = prepared.material
        out.update({"farfield_p_wave_speed": m.p_wave_speed, "farfield_density": m.density,
                    "farfield_young": m.young})
    if sim.farfield.mesh is not None:
        out["farfield_elements"] = sim.farfield.mesh.n_elements
    breakage = breakage_of(sim)
    if breakage is not None:
        out["breakage"] = breakage.report(sim.particles)
    return out


def write_run(path, result: ImpactRun, bimpam, attrs: dict | None = None):
    """Write an impact run and BIMPAM's prediction of it (:func:`bimpam_beside`) into the
    HDF5 file ``path`` (:func:`rockimpact.io.write_results`: written under a temporary name,
    then renamed): the tables, the scene, the stratum's seed, the summary and the report
    with their units, and further file ``attrs``; returns the path."""
    from ...io.results import flat, write_results
    from .scene import UNITS, scene_dict

    scene = result.prepared.scene
    facts = flat({**result.summary.as_dict(), **result.report})
    return write_results(path, {**result.tables, "bimpam": bimpam.table}, scene_dict(scene),
                         seed=result.prepared.stratum["seed"], summary=facts, scene_units=UNITS,
                         scene_file=scene.to_toml(), attrs=attrs,
                         summary_units={**report_units(facts), **ImpactSummary.UNITS})


def bimpam_beside(scene: ImpactScene):
    """BIMPAM's prediction of the same launch (the paper's calibrated parameters)."""
    from ...macro import BIMPAM, Launch, MacroBlock

    model = BIMPAM(MacroBlock(radius=scene.block_radius, mass=scene.block_mass))
    return model.solve(Launch(theta0=scene.theta0, height=scene.height))
