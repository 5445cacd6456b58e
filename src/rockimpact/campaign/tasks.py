"""What a campaign's workers do: pluviate one stratum into the shared cache, and run one run
into its own file, ``DIR/runs/<key>.h5`` (written under a temporary name, then renamed, so a
file under its final name is a finished run)."""

from __future__ import annotations

import contextlib
import json
import os
import time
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


def pluviate(scene, cache: str) -> str:
    """Pluviate ``scene``'s stratum into the cache ``cache`` (and measure its P-wave speed
    under the scene's law, cached beside it); returns its cache key."""
    from ..scenes.impact.stages import pluviated_stratum, stratum_impedance

    with cache_at(cache):
        stratum = pluviated_stratum(scene)
        stratum_impedance(scene, stratum)
    return stratum.key


def checkpoint_path(folder, key: str) -> Path:
    """Where the DEM-FE run ``key`` of the campaign in ``folder`` keeps its checkpoint."""
    return Path(folder) / "checkpoints" / f"{key}.h5"


def run(spec: Run, folder: str, cache: str, stratum: str | None = None,
        checkpoint_every: float | None = None) -> dict:
    """Run ``spec`` and write ``DIR/runs/<key>.h5``; ``stratum`` (the key a pluviation task
    returned) only orders it after that task. A DEM-FE run writes its checkpoint every
    ``checkpoint_every`` [s] of simulated time, and goes on from the one it finds (a task
    that died). Returns {"key", "seconds", "restarted_at_step"}."""
    start = time.perf_counter()
    path = run_path(folder, spec.key)
    restarted = -1
    with cache_at(cache):
        if spec.model == "dem-fe":
            restarted = _dem_fe(spec, path, checkpoint_path(folder, spec.key), checkpoint_every)
        else:
            _bimpam(spec, path)
    return {"key": spec.key, "seconds": time.perf_counter() - start,
            "restarted_at_step": restarted}


def _attrs(spec: Run) -> dict:
    from ..parallel import threading_report

    report = threading_report()
    return {"campaign_key": spec.key, "campaign_model": spec.model,
            "campaign_point": json.dumps(spec.point, sort_keys=True),
            "campaign_seed": -1 if spec.seed is None else int(spec.seed),
            "threads": report["threads"], "threading_layer": report["threading_layer"]}


def _dem_fe(spec: Run, path: Path, checkpoint: Path, every: float | None) -> int:
    """The run, from its checkpoint if there is one; returns the step it went on from (-1:
    from the start)."""
    import warnings

    from ..errors import ParameterError
    from ..io.checkpoint import Checkpoints
    from ..scenes import impact as im

    checkpoints = Checkpoints(checkpoint, every) if every else None
    result = None
    if checkpoint.exists():
        try:
            result = im.resume(checkpoint, checkpoints=checkpoints)
        except ParameterError as error:  # unreadable: set aside, run from the start
            aside = checkpoint.with_name(checkpoint.name + ".unreadable")
            checkpoint.replace(aside)
            warnings.warn(f"{error}; it is set aside as {aside.name} and the run starts again",
                          RuntimeWarning, stacklevel=2)
    if result is None:
        result = im.run(spec.scene, checkpoints=checkpoints)
    if result.interrupted:  # an interrupted run is no result: nothing is written
        raise KeyboardInterrupt(f"run {spec.key} was interrupted")
    im.write_run(path, result, im.bimpam_beside(spec.scene), attrs=_attrs(spec))
    checkpoint.unlink(missing_ok=True)  # the run is whole: its checkpoint is spent
    return int(result.report["restarted_at_step"])


def _bimpam(spec: Run, path: Path) -> None:
    from ..io.results import flat, write_results
    from ..scenes.impact import UNITS, bimpam_beside, scene_dict
    from ..summary import ImpactSummary

    solution = bimpam_beside(spec.scene)
    write_results(path, {"block": solution.table}, scene_dict(spec.scene), seed=None,
                  summary=flat(solution.summary.as_dict()), scene_units=UNITS,
                  summary_units=ImpactSummary.UNITS, scene_file=spec.scene.to_toml(),
                  attrs=_attrs(spec))
