"""What a campaign's workers do: prepare one stratum in the shared cache (its pluviation and
its P-wave speed under each law that impacts it), keep the end of the stage iii that several
runs share in it, and run one run into its own file,
``DIR/runs/<key>.h5`` (written under a temporary name, then renamed, so a file under its
final name is a finished run), its progress in ``DIR/logs/<key>.log``."""

from __future__ import annotations

import contextlib
import os
import time
import warnings
from pathlib import Path

from .spec import Run


@contextlib.contextmanager
def cache_at(folder: str):
    """The stratum cache in ``folder`` while inside (the campaign's, on every worker)."""
    before = os.environ.get("ROCKIMPACT_CACHE")
    os.environ["ROCKIMPACT_CACHE"] = folder
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("ROCKIMPACT_CACHE", None)
        else:
            os.environ["ROCKIMPACT_CACHE"] = before


def run_path(folder, key: str) -> Path:
    """Where the run ``key`` of the campaign in ``folder`` is stored."""
    return Path(folder) / "runs" / f"{key}.h5"


def checkpoint_path(folder, key: str) -> Path:
    """Where the DEM-FE run ``key`` of the campaign in ``folder`` keeps its checkpoint."""
    return Path(folder) / "checkpoints" / f"{key}.h5"


def log_path(folder, key: str) -> Path:
    """The progress of the run ``key`` of the campaign in ``folder``."""
    return Path(folder) / "logs" / f"{key}.log"


def prepare_stratum(scenes: list, cache: str, threads: int | None = None) -> str:
    """Pluviate the stratum of ``scenes`` (they share it) into the cache ``cache`` and
    measure its P-wave speed under each of their laws (cached beside it), with at most
    ``threads`` threads; returns its cache key."""
    from ..parallel import at_most
    from ..scenes.impact.stages import pluviated_stratum, stratum_impedance

    with cache_at(cache), at_most(threads):
        stratum = pluviated_stratum(scenes[0])
        for scene in scenes:
            stratum_impedance(scene, stratum)
    return stratum.key


def prepare_equilibrium(scene, cache: str, after: str | None = None,
                        threads: int | None = None) -> dict:
    """Run stage iii of ``scene`` and keep its end in the cache ``cache`` (for the runs that
    share its stratum and settings, :mod:`rockimpact.io.equilibria`), with at most
    ``threads`` threads, as the runs have; ``after`` (the key a stratum task returned) only
    orders it after that task. It never fails: a stage iii that does (or is not kept) leaves
    each run to do its own, which then fails or not on its own. Returns {"key": the kept
    state's key, "" if none, "warnings"}."""
    import dataclasses

    from ..parallel import at_most
    from ..scenes.impact.stages import prepare

    with warnings.catch_warnings(record=True) as caught, cache_at(cache), at_most(threads):
        warnings.simplefilter("always")
        try:  # (one run's field_every is checked against the step by that run)
            stages = prepare(dataclasses.replace(scene, field_every=0.0)).stages
            key = stages["equilibrium_key"] if stages.get("equilibrium_kept") else ""
        except Exception as error:  # noqa: BLE001 - said; each run then tries its own
            warnings.warn(f"the shared stage iii failed ({type(error).__name__}: {error}); "
                          "each of its runs does its own", RuntimeWarning, stacklevel=1)
            key = ""
    return {"key": key, "warnings": [str(w.message) for w in caught]}


def run(spec: Run, folder: str, cache: str, after: str | None = None,
        checkpoint_every: float | None = None, threads: int | None = None) -> dict:
    """Run ``spec`` and write ``DIR/runs/<key>.h5``, its progress in ``DIR/logs/<key>.log``;
    ``after`` (the key a stratum or equilibrium task returned) only orders it after that
    task. A DEM-FE
    run writes its checkpoint every ``checkpoint_every`` [s] of simulated time, and goes on
    from the one it finds (a task that died). Its kernels use at most ``threads`` threads
    (Numba's count is set per calling thread, and a worker whose process imported Numba
    before its environment was set has a pool of all the cores). Returns {"key",
    "seconds", "restarted_at_step", "warnings"} (the warnings raised on the worker, which
    the client prints)."""
    from ..parallel import at_most

    start = time.perf_counter()
    path = run_path(folder, spec.key)
    log = log_path(folder, spec.key)
    log.parent.mkdir(parents=True, exist_ok=True)
    restarted = -1
    with warnings.catch_warnings(record=True) as caught, open(log, "a") as stream, \
            contextlib.redirect_stderr(stream), cache_at(cache), at_most(threads):
        warnings.simplefilter("always")
        print(f"{time.strftime('%Y-%m-%d %H:%M:%S')} run {spec.key}: {spec.model}, "
              f"{spec.point}, seed {spec.seed}", file=stream, flush=True)
        if spec.model == "dem-fe":
            restarted = _dem_fe(spec, path, checkpoint_path(folder, spec.key), checkpoint_every)
        else:
            _bimpam(spec, path)
        seconds = time.perf_counter() - start
        print(f"{time.strftime('%Y-%m-%d %H:%M:%S')} done in {seconds:.1f} s: {path.name}",
              file=stream, flush=True)
    return {"key": spec.key, "seconds": seconds, "restarted_at_step": restarted,
            "warnings": [str(w.message) for w in caught]}


def _attrs(spec: Run) -> dict:
    import json

    from ..parallel import threading_report

    report = threading_report()
    return {"campaign_key": spec.key, "campaign_model": spec.model,
            "campaign_point": json.dumps(spec.point, sort_keys=True),
            "campaign_seed": -1 if spec.seed is None else int(spec.seed),
            "threads": report["threads"], "threading_layer": report["threading_layer"]}


def _dem_fe(spec: Run, path: Path, checkpoint: Path, every: float | None) -> int:
    """The run (its progress bars on stderr, the run's log), from its checkpoint if there
    is one; returns the step it went on from (-1: from the start)."""
    from ..io.checkpoint import Checkpoints
    from ..scenes import impact as im

    checkpoints = Checkpoints(checkpoint, every) if every else None
    state = _readable_checkpoint(checkpoint)
    result = (im.resume(state, progress=True, checkpoints=checkpoints) if state is not None
              else im.run(spec.scene, progress=True, checkpoints=checkpoints))
    if result.interrupted:  # an interrupted run is no result: nothing is written
        raise RuntimeError(f"run {spec.key} was interrupted; rerun the campaign to do it")
    im.write_run(path, result, im.bimpam_beside(spec.scene), attrs=_attrs(spec))
    checkpoint.unlink(missing_ok=True)  # the run is whole: its checkpoint is spent
    return int(result.report["restarted_at_step"])


def _readable_checkpoint(checkpoint: Path):
    """The checkpoint's (state, attrs), or None: none there, or one that cannot be read
    (set aside under a name of its own, with a warning, and the run starts again)."""
    from ..errors import ParameterError
    from ..io.checkpoint import read_checkpoint

    if not checkpoint.exists():
        return None
    try:
        return read_checkpoint(checkpoint)
    except ParameterError as error:
        aside = checkpoint.with_name(f"{checkpoint.name}.{time.strftime('%Y%m%d-%H%M%S')}"
                                     ".unreadable")
        checkpoint.replace(aside)
        warnings.warn(f"{error}; it is set aside as {aside.name} and the run starts again",
                      RuntimeWarning, stacklevel=2)
        return None


def _bimpam(spec: Run, path: Path) -> None:
    from ..io.results import flat, write_results
    from ..scenes.impact import UNITS, bimpam_beside, scene_dict
    from ..summary import ImpactSummary

    solution = bimpam_beside(spec.scene)
    write_results(path, {"block": solution.table}, scene_dict(spec.scene), seed=None,
                  summary=flat(solution.summary.as_dict()), scene_units=UNITS,
                  summary_units=ImpactSummary.UNITS, scene_file=spec.scene.to_toml(),
                  attrs=_attrs(spec))
