"""The ``rockimpact`` command.

    rockimpact demo [--out DIR] [--height H] [--theta DEG] [--json]
    rockimpact stratum --size LX LY LZ --d50 D --cu CU [--mu0 MU | --dr DR] [--fall-height H]
                       [--rain-stiffness F] [--seed S] [--json] [--out FILE]
    rockimpact bimpam [--height H | --speed V0] [--theta DEG] [--slope DEG] [--mass M]
                      [--radius R] [--aspect A] [--spin W] [--set NAME=VALUE ...]
                      [--option NAME=VALUE ...] [--json] [--out FILE]
    rockimpact bimpam sweep --heights H ... --thetas DEG ... --out DIR [--me MPa]
    rockimpact impact [SCENE.toml] [--height H] [--theta DEG] [--scale demo|paper]
                      [--farfield NAME] [--paraview] [--checkpoint-every T] [--fresh-equilibrium]
                      [--json] [--out DIR]
    rockimpact impact --restart DIR/checkpoint.h5 --out DIR2
    rockimpact campaign FILE --out DIR [--workers N | --scheduler ADDRESS] [--report]
                        [--json] [--quiet]
    rockimpact bench {throughput,stability} [args...]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from . import constants


def _demo(args) -> int:
    from .io import output_folder, write_results
    from .io.results import flat
    from .scenes import drop
    from .scenes.impact.scene import check_theta0_degrees

    check_theta0_degrees("--theta", args.theta)
    scene = drop.DropScene(height=args.height, theta=math.radians(args.theta),
                           max_time=args.max_time)
    out = output_folder(args.out, ("demo.h5", "demo_block.png"), args.overwrite)
    result = drop.run(scene, progress=not args.quiet)
    s = result.summary
    facts = {**s.as_dict(), **result.report}
    h5 = write_results(out / "demo.h5", {"block": result.block, "energy": result.energy},
                       drop.scene_dict(scene), seed=0, summary=flat(facts))
    png = out / "demo_block.png"
    drop.plot(result.block, png)
    summary = {**facts, "results": str(h5), "figure": str(png)}
    summary.update({k: v for k, v in result.sim.report().items()
                    if k in ("threads", "threading_layer")})
    if args.json:
        print(json.dumps(summary))
    else:
        v0 = math.sqrt(2 * constants.GRAVITY * scene.height)
        print(f"Block R = {scene.block_radius} m, m = {scene.block_mass} kg, H = {scene.height} m "
              f"(V0 = {v0:.3f} m/s) into {summary['n_grains']} grains")
        print(f"  peak deceleration a_z,peak = {s.a_z_peak_g:.1f} g "
              f"at t = {s.t_az_peak * 1e3:.1f} ms")
        print(f"  penetration u_z,max        = {s.u_z_max * 1e3:.1f} mm")
        print(f"  restitution e_z            = {s.e_z:.3f}")
        print(f"  energy ledger error        = {s.energy_error:.2e} of E_kin,in")
        print(f"  {summary['steps']} steps in {summary['seconds']:.1f} s; results {h5}, "
              f"figure {png}")
    return 0


#: The run facts the impact command prints beside the summary.
IMPACT_REPORT = ("n_grains", "steps", "impact_time", "seconds", "farfield", "impedance_choice",
                 "stratum_p_wave_speed", "interrupted", "left_the_grains", "labiouse_me",
                 "psteps_per_s", "rebuilds", "fast_skin", "phase_seconds", "quality")


#: What an impact run writes into its folder.
IMPACT_FILES = ("scene.toml", "impact.h5", "impact_block.png", "impact_energy.png",
                "impact_probes.png", "paraview")


def _impact(args) -> int:
    from .io import output_folder
    from .scenes import impact as im

    checkpoints = None
    if args.restart:
        scene = _restarted_scene(args)
    else:
        scene = _impact_scene(args)
    stratum = im.stratum_from_file(args.stratum, scene) if args.stratum else None
    if args.checkpoint_every is not None:
        from .errors import ParameterError, check_positive
        from .io.checkpoint import Checkpoints

        check_positive("--checkpoint-every", args.checkpoint_every, "s")
        if args.paraview:
            raise ParameterError("--paraview and --checkpoint-every do not combine yet (the "
                                 "ParaView writers hold open files a checkpoint cannot keep)")
        checkpoints = Checkpoints(Path(args.out) / "checkpoint.h5", args.checkpoint_every)
    out = output_folder(args.out, IMPACT_FILES + ("checkpoint.h5",), args.overwrite)
    (out / "scene.toml").write_text(scene.to_toml())
    if stratum is None and not args.restart:
        _announce_pluviation(scene)
    try:
        if args.restart:
            return _impact_outputs(args, out, im.resume(args.restart, progress=not args.quiet,
                                                        checkpoints=checkpoints))
        prepared = im.prepare(scene, progress=not args.quiet, stratum=stratum,
                              checkpoints=checkpoints,
                              reuse_equilibrium=not args.fresh_equilibrium)
    except KeyboardInterrupt:
        kept = checkpoints is not None and checkpoints.path.exists()
        print(f"rockimpact impact: interrupted while preparing the stratum and stage iii; "
              f"only {out / 'scene.toml'}"
              + (f" and the last checkpoint, {checkpoints.path}," if kept else "")
              + " were written", file=sys.stderr)
        return 130
    if args.paraview:
        from .io.paraview import FarFieldWriter, GrainWriter
        from .triggers import Every

        sim = prepared.sim
        sim.recorders.append(GrainWriter(out / "paraview", Every(seconds=2e-3)))
        if sim.farfield.mesh is not None:
            sim.recorders.append(FarFieldWriter(out / "paraview" / "farfield.xdmf",
                                                sim.farfield.mesh, Every(seconds=2e-3)))
    result = im.run(scene, progress=not args.quiet, prepared=prepared, checkpoints=checkpoints)
    return _impact_outputs(args, out, result)


def _impact_scene(args):
    """The scene of the impact command: the file (or the scale's values), the flags over
    it; every check before any work."""
    from .scenes import impact as im
    from .scenes.impact.scene import check_theta0_degrees

    overrides = {k: v for k, v in (("height", args.height), ("farfield", args.farfield))
                 if v is not None}
    if args.theta is not None:
        check_theta0_degrees("--theta", args.theta)
        overrides["theta0"] = math.radians(args.theta)
    if args.crushable:
        overrides.update(contact="hertz", crushable=1)
    if args.scene:
        return im.ImpactScene.from_toml(args.scene, args.scale, args.quality, **overrides)
    return im.ImpactScene.from_dict({}, args.scale, args.quality, **overrides)


def _restarted_scene(args):
    """The scene of the checkpoint ``--restart`` names (read without its state); a restart
    takes no other scene."""
    import tomllib

    from .errors import ParameterError
    from .io.checkpoint import read_checkpoint_attrs
    from .scenes import impact as im

    given = [flag for flag, value in (("a scene file", args.scene), ("--scale", args.scale),
                                      ("--quality", args.quality),
                                      ("--height", args.height), ("--theta", args.theta),
                                      ("--farfield", args.farfield), ("--stratum", args.stratum),
                                      ("--paraview", args.paraview or None),
                                      ("--crushable", args.crushable or None)) if value]
    if given:
        raise ParameterError(f"--restart goes on with the run of its checkpoint, whose scene it "
                             f"holds: give no {', '.join(given)}")
    attrs = read_checkpoint_attrs(args.restart, "--restart")
    if attrs.get("phase") == "pluviation":
        raise ParameterError(f"--restart {args.restart} is a pluviation's checkpoint, not an "
                             "impact's: the pluviation goes on from it by itself when its "
                             "stratum is asked for again (rockimpact stratum or impact with "
                             "the same grains, box and seed)")
    return im.ImpactScene.from_dict(tomllib.loads(attrs["scene_file"]))


def _impact_outputs(args, out: Path, result) -> int:
    """Write the impact's results and figures into ``out`` and print its summary."""
    from .scenes import impact as im
    from .scenes.impact.plots import plot_block, plot_energy, plot_grading, plot_probes
    from .summary import ImpactSummary

    scene = result.prepared.scene
    bimpam = im.bimpam_beside(scene)
    s, r, b = result.summary, result.report, bimpam.summary
    h5 = im.write_run(out / "impact.h5", result, bimpam)
    title = (f"H = {scene.height:g} m, theta0 = {math.degrees(scene.theta0):g} deg, "
             f"far field {scene.farfield} ({r['n_grains']} grains)"
             + (", interrupted" if result.interrupted else ""))
    figures = [plot_block(result.tables["block"], bimpam.table, out / "impact_block.png", title),
               plot_energy(result.tables["energy"], s.e_kin_in, out / "impact_energy.png")]
    if len(result.tables["probes"]):
        figures.append(plot_probes(result.tables["probes"], im.PROBES_X_OVER_R,
                                   im.PROBES_Z_OVER_R, im.COORDINATION_Z_OVER_R,
                                   out / "impact_probes.png"))
    if "grading" in result.tables:
        figures.append(plot_grading(result.tables["grading"], out / "impact_grading.png"))
    summary = {k: getattr(s, k) for k in ImpactSummary.SHOWN}
    summary.update({k: r[k] for k in IMPACT_REPORT})
    summary["farfield_p_wave_speed"] = r.get("farfield_p_wave_speed")
    summary["quality_error"] = r.get("quality_error")
    if "breakage" in r:
        summary["breakage"] = r["breakage"]
    summary["bimpam"] = {k: getattr(b, k) for k in ImpactSummary.SHOWN}
    summary.update({"results": str(h5), "figures": [str(f) for f in figures]})
    if not (result.interrupted or r["left_the_grains"]):
        print(f"rockimpact impact: the block still touched the grains at max_time "
              f"({scene.max_time * 1e3:g} ms of impact): u_z,max is the deepest point of the "
              "whole run (a block that has not left the grains may sink again later), e_z "
              "and the final values those of then; a longer max_time lets it leave them",
              file=sys.stderr, flush=True)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"Block R = {scene.block_radius} m, m = {scene.block_mass} kg, H = {scene.height} m, "
              f"theta0 = {math.degrees(scene.theta0):g} deg; {r['n_grains']} grains, far field "
              f"{scene.farfield}, {r['steps']} steps ({r['impact_time'] * 1e3:.1f} ms of impact) "
              f"in {r['seconds']:.1f} s")
        if result.interrupted:
            print("INTERRUPTED: the values below are those of the impact up to the stop")
        print(f"{'':22}{'DEM-FE':>10}{'BIMPAM':>10}")
        for k in ImpactSummary.SHOWN:
            dem, mac = getattr(s, k), getattr(b, k)
            cell = [f"{v:10.4g}" if isinstance(v, (int, float)) else f"{'-':>10}" for v in (dem, mac)]
            print(f"  {k:20}" + "".join(cell))
        print(f"  {r['quality_error']}" if "quality_error" in r else
              "  quality custom: not a preset's settings (--quality draft, standard or paper "
              "states its measured error; docs page accuracy)")
        print(f"  results: {h5}")
    return 130 if result.interrupted else 0


def _campaign(args) -> int:
    from . import campaign as cp
    from .io import output_folder

    c = cp.Campaign.from_toml(args.file)  # every run checked before any work
    if args.workers is not None and args.scheduler:
        from .errors import ParameterError

        raise ParameterError("give either --workers (a local cluster) or --scheduler (an "
                             "existing one), not both")
    out = output_folder(args.out, ())
    say = (lambda text: None) if args.quiet else (lambda text: print(text, file=sys.stderr,
                                                                       flush=True))
    _keep_campaign_file(Path(args.file), out, say)
    outcome = None
    if not args.report:
        outcome = cp.execute(c, out, workers=args.workers, scheduler=args.scheduler,
                             progress=not args.quiet, say=say)
    gathered, paths = cp.report(c, out)
    summary = {"runs": len(c.runs()), "finished": len(gathered.rows),
               "missing": len(gathered.missing), "points": len(gathered.ensemble), **paths}
    if outcome is not None:
        summary.update({"ran": len(outcome.ran), "skipped": len(outcome.done),
                        "restarted": outcome.restarted,
                        "failed": outcome.failed, "pluviated": len(outcome.pluviated),
                        "equilibria_shared": len(outcome.equilibria),
                        "interrupted": outcome.interrupted, "workers": outcome.workers,
                        "threads_per_worker": outcome.threads_per_worker,
                        "seconds": outcome.seconds})
    mixed = [point for point in gathered.ensemble if ";" in point["made_by"]]
    summary["mixed_points"] = len(mixed)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"campaign {args.file}: {summary['finished']} of {summary['runs']} runs finished"
              + (f" ({summary['ran']} now, {len(outcome.restarted)} of them from a "
                 f"checkpoint, {summary['skipped']} before, {len(outcome.failed)} failed) in "
                 f"{outcome.seconds:.0f} s on {outcome.workers} worker(s)"
                 + (f" x {outcome.threads_per_worker} Numba thread(s)"
                    if outcome.threads_per_worker else "") if outcome else "")
              + f"; tables {paths['table']}, {paths['ensemble']}, {paths['h5']}"
              + (f"; figures in {out / 'figures'}" if paths["figures"] else ""))
    if mixed and not args.quiet:
        print(f"campaign: {len(mixed)} point(s) mix runs of other commits, versions, threads or "
              "CPUs (ensemble.csv, made_by): rerun those runs to compare like with like",
              file=sys.stderr)
    if outcome is not None and outcome.interrupted:
        return 130
    return 1 if outcome is not None and outcome.failed else 0


def _keep_campaign_file(path: Path, out: Path, say) -> None:
    """A copy of the campaign file in ``out``; a different earlier copy is kept aside under
    a dated name, not overwritten."""
    import datetime

    copy, text = out / "campaign.toml", path.read_text()
    if copy.exists() and copy.read_text() != text:
        stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
        aside = out / f"campaign-{stamp}.toml"
        copy.replace(aside)
        say(f"campaign: {out} held another campaign file; it is kept as {aside.name}")
    copy.write_text(text)


def _rounded(n: int) -> int:
    """``n`` to two significant figures (an estimate's worth)."""
    return int(round(n, 2 - len(str(int(n)))))


def _announce_pluviation(scene) -> None:
    """Say, before it starts, that the stratum must be pluviated first and roughly how long
    that takes (it is cached for the next run)."""
    from .io.packings import cache_folder, goes_on, is_cached

    plu = scene.pluviation()
    if is_cached(plu, scene.seed):
        return
    grains, seconds = plu.estimate(scene.seed)
    took = f"{seconds / 60:.0f} min" if seconds >= 90 else f"{seconds:.0f} s"
    box = f"{scene.dem_width:g} x {scene.dem_width:g} x {scene.dem_depth:g} m"
    going_on = (" (going on from the checkpoint of an interrupted one)"
                if goes_on(plu, scene.seed) else "")
    print(f"rockimpact impact: no stratum for this scene in the cache ({cache_folder()}): "
          f"pluviating about {_rounded(grains):,} grains into {box} first{going_on}, roughly "
          f"{took} on two cores in all (once; then cached)", file=sys.stderr, flush=True)


def _stratum(args) -> int:
    from dataclasses import replace

    from .errors import ParameterError
    from .generate import PSD, Pluviation
    from .generate.density import cached_friction_for_dr
    from .io.packings import cached_packing, save_packing

    import time

    from .errors import check_fraction, check_nonnegative

    start = time.perf_counter()
    if args.dr is not None and args.mu0 is not None:
        raise ParameterError("give either --mu0 or --dr, not both")
    if args.mu0 is not None:
        check_nonnegative("--mu0", args.mu0, "-")
    if args.seed < 0:
        raise ParameterError(f"--seed must be a whole number >= 0, got {args.seed} [-]")
    check_fraction("--rain-stiffness", args.rain_stiffness, "the law's stiffness")
    plu = Pluviation(PSD(args.d50, args.cu), tuple(args.size), friction=args.mu0 or 0.0,
                     fall_height=args.fall_height, rain_stiffness=args.rain_stiffness)
    bounds = None
    if args.dr is not None:
        mu0, bounds = cached_friction_for_dr(plu, args.seed, args.dr)
        plu = replace(plu, friction=mu0)
    packing, report, cached = cached_packing(plu, args.seed, progress=not args.json)
    if args.out:
        save_packing(args.out, packing, plu.parameters(), report, args.seed)
    dr = bounds.relative_density(report["void_ratio"]) if bounds else None
    out = {"n_grains": report["n_grains"], "e": report["void_ratio"], "dr": dr,
           "solid_fraction": report["solid_fraction"], "density": report["density"],
           "k0": report["k0"], "coordination": report["coordination"], "d10": report["d10"],
           "d50": report["d50"], "d60": report["d60"], "seconds": time.perf_counter() - start,
           "generation_seconds": report["seconds"], "cached": cached, "seed": args.seed,
           "mu0": plu.friction}
    if bounds:
        out.update({"e_min": bounds.e_min, "e_max": bounds.e_max, "target_dr": args.dr})
    print(json.dumps(out) if args.json else "\n".join(f"{k:>15}: {v}" for k, v in out.items()))
    return 0


def _number(name: str, text: str) -> float:
    """``text`` as a number, or a ParameterError that names the flag."""
    from .errors import ParameterError

    try:
        return float(text)
    except ValueError:
        raise ParameterError(f"{name} must be a number, got {text!r}") from None


def _typed(name: str, text: str, kind: type):
    """``text`` as the option's ``kind`` (a whole number, a number or a word), or a
    ParameterError that names the flag."""
    from .errors import ParameterError

    if kind is int:
        try:
            return int(text)
        except ValueError:
            raise ParameterError(f"{name} must be a whole number, got {text!r}") from None
    return _number(name, text) if kind is float else kind(text)


def _bimpam_model(args):
    from .errors import ParameterError
    from .macro import BIMPAM, BIMPAMOptions, BIMPAMParameters, MacroBlock

    def pairs(items, what):
        out = {}
        for item in items or []:
            if "=" not in item:
                raise ParameterError(f"{what} must read NAME=VALUE, got {item!r}")
            k, v = item.split("=", 1)
            out[k.strip()] = v.strip()
        return out

    table = BIMPAMParameters().as_table()
    values = pairs(args.set, "--set")
    unknown = set(values) - set(table)
    if unknown:
        raise ParameterError(f"unknown BIMPAM parameter(s) {sorted(unknown)}; known: {sorted(table)}")
    params = BIMPAMParameters.from_table(**{**table, **{k: _number(f"--set {k}", v)
                                                        for k, v in values.items()}})
    opts = pairs(args.option, "--option")
    defaults = BIMPAMOptions()
    typed = {k: (_typed(f"--option {k}", v, type(getattr(defaults, k)))
                 if hasattr(defaults, k) else v) for k, v in opts.items()}
    unknown = set(typed) - set(vars(defaults))
    if unknown:
        raise ParameterError(f"unknown BIMPAM option(s) {sorted(unknown)}")
    block = MacroBlock(radius=args.radius, mass=args.mass, aspect_ratio=args.aspect)
    return BIMPAM(block, params, BIMPAMOptions(**typed), dt=args.dt)


def _bimpam(args) -> int:
    if getattr(args, "action", None) == "sweep":
        return _bimpam_sweep(args)
    if getattr(args, "action", None) == "law":
        return _bimpam_law(args)
    from .macro import Launch
    from .summary import ImpactSummary

    if args.height is None and args.speed is None:
        args.height = constants.FALL_HEIGHT  # the reference test; Launch refuses both at once
    _check_inclinations("--theta", [args.theta])
    _check_inclinations("--slope", [args.slope])
    model = _bimpam_model(args)
    launch = Launch(theta0=math.radians(args.theta), height=args.height, speed=args.speed,
                    spin=args.spin, slope=math.radians(args.slope))
    result = model.solve(launch)
    s = result.summary
    out = {k: getattr(s, k) for k in ImpactSummary.SHOWN}
    out.update({"ended": s.ended, "v0": launch.v0})
    if args.out:
        from .io import write_results

        scene = {"launch": vars(launch), "block": vars(model.block),
                 "parameters": model.parameters.as_table(), "options": vars(model.options),
                 "dt": model.dt}
        write_results(args.out, {"block": result.table}, scene, summary={
            k: v for k, v in s.as_dict().items() if v is not None})
        out["results"] = str(args.out)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"BIMPAM: R = {model.block.radius} m, m = {model.block.mass} kg, V0 = "
              f"{launch.v0:.3f} m/s at theta0 = {args.theta:g} deg, slope {args.slope:g} deg")
        for k, v in out.items():
            print(f"  {k:>17}: {v}")
    return 0


def _bimpam_sweep(args) -> int:
    import time

    from .errors import check_positive
    from .macro import sweep

    check_positive("--heights", args.heights, "m")
    _check_inclinations("--thetas", args.thetas)
    model = _bimpam_model(args)
    start = time.perf_counter()
    rows = sweep.run(model, args.heights, [math.radians(t) for t in args.thetas])
    out = Path(args.out)
    csv_path = sweep.write_csv(rows, out / "bimpam_sweep.csv")
    figs = sweep.figures(model, rows, out, plate_modulus=args.me * 1e6)
    print(json.dumps({"csv": str(csv_path), "figures": [str(f) for f in figs],
                      "impacts": len(rows), "seconds": time.perf_counter() - start}))
    return 0


def _check_inclinations(flag: str, degrees) -> None:
    from .errors import ParameterError

    for t in degrees:
        if not 0.0 <= t < 90.0:
            raise ParameterError(f"{flag} must lie in [0, 90) deg, got {t:g} [deg]")


def _bimpam_law(args) -> int:
    from .errors import check_positive
    from .io import output_folder
    from .macro.impact_law import impact_law_table, write_law_csv

    _check_inclinations("--slope", [args.slope])
    check_positive("--speeds", args.speeds, "m/s")
    _check_inclinations("--thetas", args.thetas)
    path = Path(args.out)
    output_folder(path.parent, (path.name,), args.overwrite, option="--out's folder")
    rows = impact_law_table(args.speeds, args.thetas, math.radians(args.slope),
                            model=_bimpam_model(args))
    write_law_csv(rows, path)
    print(json.dumps({"csv": str(path), "impacts": len(rows)}))
    return 0


def _bench(args) -> int:
    import runpy

    root = Path(__file__).resolve().parents[2] / "benchmarks"
    script = root / f"dem_{args.which}.py"
    if not script.exists():
        print(f"benchmark {script} is not in this installation (run from a source checkout)",
              file=sys.stderr)
        return 2
    sys.argv = [str(script)] + args.rest
    runpy.run_path(str(script), run_name="__main__")
    return 0


def main(argv=None) -> int:
    from . import __version__

    ap = argparse.ArgumentParser(prog="rockimpact", description="Rock blocks hitting granular strata")
    ap.add_argument("--version", action="version", version=f"rockimpact {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="drop the paper's block into the shipped settled bed")
    d.add_argument("--out", default="results/demo", help="output folder")
    d.add_argument("--height", type=float, default=constants.FALL_HEIGHT, help="fall height H [m]")
    d.add_argument("--theta", type=float, default=0.0, help="inclination from the vertical [deg]")
    d.add_argument("--max-time", type=float, default=0.15, help="longest impact [s]")
    d.add_argument("--json", action="store_true", help="print the summary as JSON")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.add_argument("--overwrite", action="store_true", help="replace an earlier run's results "
                   "in --out (refused otherwise)")
    d.set_defaults(func=_demo)
    st = sub.add_parser("stratum", help="pluviate a granular stratum (cached by parameters)")
    st.add_argument("--size", type=float, nargs=3, required=True, metavar=("LX", "LY", "LZ"),
                    help="box [m]")
    st.add_argument("--d50", type=float, default=constants.D50, help="median diameter [m]")
    st.add_argument("--cu", type=float, default=constants.CU, help="D60/D10 [-]")
    st.add_argument("--mu0", type=float, default=None, help="deposition friction [-] (0)")
    st.add_argument("--fall-height", type=float, default=0.2, help="fall of the rain [m]")
    st.add_argument("--rain-stiffness", type=float, default=1.0, metavar="F",
                    help="the contacts' stiffness while the grains rain, a fraction of the "
                    "law's [-] (1; 0.25 takes 0.6 of the steps and packs a little denser: "
                    "docs, strata)")
    st.add_argument("--dr", type=float, default=None, help="target relative density [-]: mu0 is searched on a small specimen "
                    "(e_min, e_max cached), then the box is pluviated once")
    st.add_argument("--seed", type=int, default=constants.STRATUM_SEED,
                    help=f"random seed [-] ({constants.STRATUM_SEED}, as 'impact')")
    st.add_argument("--json", action="store_true")
    st.add_argument("--out", default=None, help="also write the packing (HDF5)")
    st.set_defaults(func=_stratum)
    bp = sub.add_parser("bimpam", help="solve an impact with the BIMPAM macroelement")

    def model_args(parser, inherit=False):
        # after "sweep" the same flags must not reset what was given before it
        def default(value):
            return argparse.SUPPRESS if inherit else value

        parser.add_argument("--mass", type=float, default=default(constants.BLOCK_MASS),
                            help="block mass [kg]")
        parser.add_argument("--radius", type=float, default=default(constants.BLOCK_RADIUS),
                            help="block radius [m]")
        parser.add_argument("--aspect", type=float, default=default(1.0), help="ellipse A/C [-]")
        parser.add_argument("--dt", type=float, default=default(4e-5), help="largest time step [s]")
        parser.add_argument("--set", action="append", default=default(None), metavar="NAME=VALUE",
                            help="a Table-4 parameter in Table-4 units (kN/m3, deg, %%)")
        parser.add_argument("--option", action="append", default=default(None),
                            metavar="NAME=VALUE",
                            help="an open choice of the reconstruction (docs: bimpam)")

    model_args(bp)
    bp.add_argument("--height", type=float, default=None, help="fall height H [m] (4.9)")
    bp.add_argument("--speed", type=float, default=None, help="impact speed V0 [m/s]")
    bp.add_argument("--theta", type=float, default=0.0, help="inclination from the normal [deg]")
    bp.add_argument("--slope", type=float, default=0.0, help="stratum inclination [deg]")
    bp.add_argument("--spin", type=float, default=0.0, help="initial spin [rad/s]")
    bp.add_argument("--json", action="store_true", help="print the summary as JSON")
    bp.add_argument("--out", default=None, help="also write the history (HDF5)")
    bp.set_defaults(func=_bimpam)
    bsub = bp.add_subparsers(dest="action")
    sw = bsub.add_parser("sweep", help="sweep heights and inclinations; CSV and figures")
    model_args(sw, inherit=True)
    sw.add_argument("--heights", type=float, nargs="+", default=[4.9, 10.0, 20.0, 38.6],
                    help="fall heights [m]")
    sw.add_argument("--thetas", type=float, nargs="+", default=[0.0, 20.0, 40.0, 60.0],
                    help="inclinations from the normal [deg]")
    sw.add_argument("--me", type=float, default=15.0, help="plate-load modulus of the "
                    "Labiouse correlation [MPa]")
    sw.add_argument("--out", required=True, help="output folder")
    law = bsub.add_parser("law", help="the impact law for trajectory codes: restitution, "
                          "peak force, penetration and duration over incoming speed and "
                          "angle, as CSV with units")
    model_args(law, inherit=True)
    law.add_argument("--speeds", type=float, nargs="+", default=[5.0, 10.0, 15.0, 20.0, 25.0],
                     help="incoming speeds [m/s]")
    law.add_argument("--thetas", type=float, nargs="+", default=[0.0, 15.0, 30.0, 45.0, 60.0],
                     help="inclinations from the stratum's normal [deg]")
    law.add_argument("--slope", type=float, default=0.0, help="stratum inclination [deg]")
    law.add_argument("--out", required=True, help="CSV file")
    law.add_argument("--overwrite", action="store_true", help="replace an existing file")
    from .farfield.backends import far_field_backends, far_field_names
    from .scenes.impact.quality import QUALITIES

    im = sub.add_parser("impact", help="the coupled DEM-far-field impact (the paper's "
                        "five stages) with BIMPAM beside it")
    im.add_argument("scene", nargs="?", default=None, help="scene file (TOML); paper values "
                    "for what it leaves out")
    im.add_argument("--height", type=float, default=None, help="fall height H [m] (4.9)")
    im.add_argument("--theta", type=float, default=None, help="inclination theta0 [deg] (0)")
    im.add_argument("--scale", choices=["demo", "paper", "appendix-b"], default=None,
                    help="DEM box and far field: the paper's (4 m, L = 6 m; the default), a "
                    "small demo, or the paper's Appendix B (crushable grains, b = 3 m, "
                    "E = 150 MPa); overrides the file's")
    im.add_argument("--quality", choices=list(QUALITIES), default=None,
                    help="a preset of the box, far field, grains and step, with its measured "
                    "error against the paper's settings (docs: accuracy): draft (the demo box "
                    "at safety 0.4), standard (the paper's cube at safety 0.8, 1 m elements "
                    "subcycled by 4, stage iii 25 ms) or paper (the paper's); instead of "
                    "--scale; overrides the file's")
    im.add_argument("--crushable", action="store_true", help="crushable Hertz-Mindlin grains "
                    "(scene keys contact = 'hertz', crushable = 1; their parameters from the "
                    "scene file)")
    im.add_argument("--farfield", choices=far_field_names(), default=None,
                    help="far-field backend: " + "; ".join(
                        f"{b.name}: {b.summary}" for b in far_field_backends()))
    im.add_argument("--stratum", default=None, metavar="FILE", help="impact this packing "
                    "(written by 'rockimpact stratum --out'; it must fill the scene's DEM box) "
                    "instead of the scene's own")
    im.add_argument("--paraview", action="store_true", help="also write grain and force VTU "
                    "frames (PVD index) and the far field's XDMF series, every 2 ms")
    im.add_argument("--checkpoint-every", type=float, default=None, metavar="T",
                    help="write the whole state to OUT/checkpoint.h5 every T seconds of "
                    "simulated time (stage iii and the impact)")
    im.add_argument("--restart", default=None, metavar="CHECKPOINT", help="go on with the run "
                    "of a checkpoint to its end (the uninterrupted run's result, bit for bit on "
                    "the same machine, backend and threads)")
    im.add_argument("--fresh-equilibrium", action="store_true", help="run stage iii even "
                    "where a run of the same stratum and settings kept its end in the cache "
                    "(a run that reads it gives the same tables, bit for bit), and keep "
                    "nothing")
    im.add_argument("--json", action="store_true", help="print the summary as JSON")
    im.add_argument("--quiet", action="store_true", help="no progress bar")
    im.add_argument("--out", default="results/impact", help="output folder")
    im.add_argument("--overwrite", action="store_true", help="replace an earlier run's results "
                    "in --out (refused otherwise)")
    im.set_defaults(func=_impact)
    cp = sub.add_parser("campaign", help="sweeps and ensembles of impacts on Dask, resumable; "
                        "tables, ensemble statistics and figures")
    cp.add_argument("file", help="campaign file (TOML): base scene, swept keys, packings, models")
    cp.add_argument("--out", required=True, help="campaign folder: runs/<key>.h5, campaign.csv, "
                    "ensemble.csv, campaign.h5, figures/ (rerunning resumes)")
    cp.add_argument("--workers", type=int, default=None, help="worker processes of the local "
                    "cluster (default: one per core, at most one per run); Numba threads per "
                    "worker = cores / workers")
    cp.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on an existing "
                    "Dask cluster (e.g. tcp://host:8786) instead of a local one")
    cp.add_argument("--report", action="store_true", help="only rebuild the tables and figures "
                    "from the runs on disk")
    cp.add_argument("--json", action="store_true", help="print the summary as JSON")
    cp.add_argument("--quiet", action="store_true", help="no progress")
    cp.set_defaults(func=_campaign)
    b = sub.add_parser("bench", help="run a benchmark of benchmarks/")
    b.add_argument("which", choices=["throughput", "stability"])
    b.add_argument("rest", nargs=argparse.REMAINDER)
    b.set_defaults(func=_bench)
    args = ap.parse_args(argv)
    from .errors import ParameterError, UnstableRunError

    try:
        return args.func(args)
    except ParameterError as err:
        print(f"rockimpact {args.command}: {err}", file=sys.stderr)
        return 2
    except UnstableRunError as err:  # its result is not written
        print(f"rockimpact {args.command}: the run went unstable: {err}; no result written",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
