"""Saved packings: every grain with the generation parameters, the report and the seed, in
HDF5; and a cache keyed by those parameters so that the second request for the same stratum
loads in seconds.

The cache folder is ``$ROCKIMPACT_CACHE`` or ``~/.cache/rockimpact/strata``; a packing's file
name is the SHA-256 of its parameters (the generator's algorithm version among them), seed
and rockimpact's version (JSON, sorted keys). A cache file that cannot be read (cut short,
empty, not HDF5) is named in a warning, set aside as ``<name>.unreadable`` and computed
again. While a pluviation works for the cache it keeps its checkpoint there
(``pluviating-<key>.h5``, every 10 minutes of work), so that a process stopped before the
packing is saved loses at most that: the next request goes on from it.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from pathlib import Path

import h5py
import numpy as np

from ..errors import ParameterError, RockImpactError
from ..state import ParticleState
from .atomic import written_whole
from .checkpoint import UnreadableCheckpoint, read_checkpoint_attrs


def save_packing(path, packing: ParticleState, parameters: dict, report: dict, seed: int) -> Path:
    """Write ``packing`` [SI] with its generation ``parameters``, ``report`` and ``seed``."""
    from .. import __version__

    path = Path(path)
    # a crash never leaves a half-written packing under the final name
    with written_whole(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["parameters"] = json.dumps(parameters, sort_keys=True, default=float)
        f.attrs["report"] = json.dumps(report, sort_keys=True, default=float)
        f.attrs["seed"] = int(seed)
        f.attrs["rockimpact_version"] = __version__
        for name in ("position", "radius", "mass", "inertia", "flags", "ids"):
            f.create_dataset(name, data=getattr(packing, name), compression="gzip")
    return path


def load_packing(path) -> tuple[ParticleState, dict, dict, int]:
    """(packing at rest, parameters, report, seed) from a file of :func:`save_packing`."""
    with h5py.File(path, "r") as f:
        data = {k: f[k][()] for k in ("position", "radius", "mass", "inertia", "flags", "ids")}
        parameters = json.loads(f.attrs["parameters"])
        report = json.loads(f.attrs["report"])
        seed = int(f.attrs["seed"])
    n = data["radius"].shape[0]
    zeros = np.zeros((n, 3))
    packing = ParticleState(position=data["position"], velocity=zeros.copy(),
                            angular_velocity=zeros.copy(), radius=data["radius"],
                            mass=data["mass"], inertia=data["inertia"], force=zeros.copy(),
                            torque=zeros.copy(), flags=data["flags"], ids=data["ids"])
    packing.validate()
    return packing, parameters, report, seed


def cache_folder() -> Path:
    return Path(os.environ.get("ROCKIMPACT_CACHE", Path.home() / ".cache" / "rockimpact" / "strata"))


def cache_key(parameters: dict, seed: int) -> str:
    """SHA-256 of the parameters, the seed and the version."""
    from .. import __version__

    text = json.dumps({"parameters": parameters, "seed": int(seed), "version": __version__},
                      sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class UnreadableCacheWarning(RuntimeWarning):
    """A cache file could not be read; it was set aside and its content computed again."""


def _set_aside(path: Path, error: Exception) -> None:
    aside = path.with_name(path.name + ".unreadable")
    try:
        path.replace(aside)
    except FileNotFoundError:  # another process has removed it since
        return
    warnings.warn(f"the cache file {path} cannot be read ({type(error).__name__}: {error}); "
                  f"it is set aside as {aside.name} and computed again",
                  UnreadableCacheWarning, stacklevel=3)


def _cached_path(parameters: dict, seed: int) -> Path:
    return cache_folder() / f"{cache_key(parameters, seed)}.h5"


def is_cached(generator, seed: int) -> bool:
    """Whether the packing of ``generator`` and ``seed`` is in the cache."""
    return _cached_path(generator.parameters(), seed).exists()


def checkpoint_path(generator, seed: int) -> Path:
    """Where :func:`cached_packing` keeps the checkpoint of the packing of ``generator``
    and ``seed`` while it is made (``pluviating-<key>.h5`` in the cache folder)."""
    return cache_folder() / f"pluviating-{cache_key(generator.parameters(), seed)}.h5"


def goes_on(generator, seed: int) -> bool:
    """Whether :func:`cached_packing` of ``generator`` and ``seed`` finds the checkpoint of
    an interrupted one to go on from: a file whose attributes say a pluviation's state is
    in it (read without the state; one whose state then cannot be unpickled is found only
    when it is read, and set aside)."""
    if not getattr(generator, "resumable", False):
        return False
    path = checkpoint_path(generator, seed)
    if not path.is_file():
        return False
    try:
        return read_checkpoint_attrs(path).get("phase") == "pluviation"
    except ParameterError:  # cut short, not HDF5, no state
        return False


def cached_packing(generator, seed: int, progress: bool = False):
    """The packing of ``generator.generate(seed)``, from the cache when it is there.

    A generator that is ``resumable`` (a pluviation) keeps a checkpoint beside the cache
    (:func:`checkpoint_path`) while it works, and goes on from it if an earlier process was
    stopped before the packing was saved; the checkpoint is removed once it is, or once
    the generator fails. Returns (packing, report dict, cached: bool)."""
    parameters = generator.parameters()
    path = _cached_path(parameters, seed)
    resumable = getattr(generator, "resumable", False)
    if path.exists():
        try:
            packing, _, report, _ = load_packing(path)
            if resumable:  # left by a process stopped between the save and the removal
                checkpoint_path(generator, seed).unlink(missing_ok=True)
            return packing, report, True
        except (OSError, KeyError, ValueError) as error:  # cut short, empty, not HDF5
            _set_aside(path, error)
    if resumable:
        packing, report = _generated_from_checkpoint(generator, seed, progress)
    else:
        packing, report = generator.generate(seed, progress=progress)
    save_packing(path, packing, parameters, report.as_dict(), seed)
    if resumable:
        checkpoint_path(generator, seed).unlink(missing_ok=True)
    return packing, report.as_dict(), False


def _generated_from_checkpoint(generator, seed: int, progress: bool):
    """``generator.generate(seed)`` with its checkpoint at :func:`checkpoint_path`.

    - It goes on from where an earlier process left it.
    - A checkpoint it cannot go on from (cut short, another run's), or one from which it
      fails otherwise than by the generator's own errors (written by code whose classes
      have changed since), is set aside with a warning, and the packing made anew.
    - Where the generator fails (a packing that does not settle, a value that is not
      finite: going on would fail the same way), the checkpoint is removed.
    - Where the process is stopped, or a fresh run fails otherwise, it is kept."""
    checkpoint = checkpoint_path(generator, seed)
    going_on = checkpoint.is_file()
    try:
        return _generated_or_removed(generator, seed, progress, checkpoint)
    except UnreadableCheckpoint as error:
        _set_aside(checkpoint, error)
    except RockImpactError:
        raise
    except Exception as error:  # noqa: BLE001 - a stale pickle fails in many ways
        if not going_on:
            raise
        _set_aside(checkpoint, error)
    return _generated_or_removed(generator, seed, progress, checkpoint)


def _generated_or_removed(generator, seed: int, progress: bool, checkpoint: Path):
    """``generator.generate(seed)`` with ``checkpoint``, which is removed where the
    generator fails by its own errors (a RockImpactError other than a checkpoint it cannot
    go on from)."""
    try:
        return generator.generate(seed, progress=progress, checkpoint=checkpoint)
    except UnreadableCheckpoint:
        raise
    except RockImpactError:
        checkpoint.unlink(missing_ok=True)
        raise


def _json_path(kind: str, parameters: dict, seed: int) -> Path:
    return cache_folder() / f"{kind}-{cache_key(parameters, seed)}.json"


def is_cached_json(kind: str, parameters: dict, seed: int) -> bool:
    """Whether :func:`cached_json` of these arguments would read the cache."""
    return _json_path(kind, parameters, seed).exists()


def cached_json(kind: str, parameters: dict, seed: int, compute) -> dict:
    """``compute()`` (a JSON-able dict), kept in the cache folder as
    ``<kind>-<cache_key(parameters, seed)>.json`` and read from there the next time (the
    stratum's density bounds and wave speed)."""
    path = _json_path(kind, parameters, seed)
    if path.exists():
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError) as error:
            _set_aside(path, error)
    data = compute()
    with written_whole(path) as tmp:  # two processes may compute it at once
        tmp.write_text(json.dumps(data))
    return data
