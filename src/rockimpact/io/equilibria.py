"""Stage iii's end, kept: the coupled impact's joint relaxation of the grains and the far
field (the paper's stage iii) reads nothing of the launch, so the runs of one stratum and one
set of settings that differ only in H, theta0 or what they record start from the same state.

The state at the step that ends stage iii is a checkpoint (:mod:`rockimpact.io.checkpoint`)
in the cache folder (:func:`~rockimpact.io.packings.cache_folder`), named
``equilibrium-<key>.h5``. The key is the SHA-256 of everything the state depends on: what
the caller hands in (the scene's values that stage iii reads, the stratum's grains, the
backend, the thread count) and the code, i.e. every source file of rockimpact and the
versions of Python, NumPy, SciPy, Numba and scikit-fem, and the CPU. A run that reads it
therefore gives the tables of the run that wrote it, bit for bit, and any edit of the code
starts afresh. A file that cannot be read is named in a warning, set aside as
``<name>.unreadable`` and computed again.

A state takes about 160 MB for the paper's 4 m cube (141k grains, 20k elements), 9 MB at
the demo's scale. The kept states take at most ``$ROCKIMPACT_EQUILIBRIA_GB`` gigabytes
together (2 by default; 0 keeps none): past it, the least recently used are deleted.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from .packings import _set_aside, cache_folder


def sources_digest(root) -> str:
    """SHA-256 of the Python files under ``root``: their paths (relative) and bytes."""
    root = Path(root)
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 of rockimpact's source files (:func:`sources_digest`) and of the versions and
    CPU of :func:`~rockimpact.io.results.provenance` (its commit left out: the files say
    more, uncommitted edits included), with scikit-fem's version. Computed once a process:
    a run's code does not change under it."""
    import skfem

    from .results import provenance

    facts = {k: v for k, v in provenance().items() if k != "git_commit"}
    facts["skfem_version"] = getattr(skfem, "__version__", "")
    facts["sources"] = sources_digest(Path(__file__).resolve().parent.parent)
    return hashlib.sha256(json.dumps(facts, sort_keys=True).encode()).hexdigest()


def grains_digest(packing) -> str:
    """SHA-256 of a packing's grains: positions, radii, masses, inertias, flags and ids."""
    digest = hashlib.sha256()
    for name in ("position", "radius", "mass", "inertia", "flags", "ids"):
        digest.update(np.ascontiguousarray(getattr(packing, name)).tobytes())
    return digest.hexdigest()


def equilibrium_key(settings: dict, packing, backend: str, threads: int) -> str:
    """The key of stage iii's end under ``settings`` (a JSON-able dict of what it reads),
    for the grains of ``packing``, the kernels' ``backend`` and ``threads``."""
    text = json.dumps({"settings": settings, "grains": grains_digest(packing),
                       "backend": backend, "threads": int(threads), "code": code_digest()},
                      sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def equilibrium_path(key: str) -> Path:
    """Where the state of ``key`` is kept."""
    return cache_folder() / f"equilibrium-{key}.h5"


def read_equilibrium(key: str) -> dict | None:
    """The state kept under ``key`` (the dict :func:`keep_equilibrium` wrote), or None: none
    kept, or one that cannot be read (set aside, with a warning). A state read counts as
    used now (:func:`make_room` deletes the least recently used)."""
    from ..errors import ParameterError
    from .checkpoint import read_checkpoint

    path = equilibrium_path(key)
    if not path.exists():
        return None
    try:
        state, _ = read_checkpoint(path)
        os.utime(path)
    except (ParameterError, FileNotFoundError) as error:
        if path.exists():  # (another process may have made room meanwhile)
            _set_aside(path, error)
        return None
    return state


def equilibria_limit() -> float:
    """The most the kept states may take together [bytes]: ``$ROCKIMPACT_EQUILIBRIA_GB``
    gigabytes (2 by default)."""
    from ..errors import ParameterError

    text = os.environ.get("ROCKIMPACT_EQUILIBRIA_GB", "2")
    try:
        gigabytes = float(text)
    except ValueError:
        gigabytes = float("nan")
    if not gigabytes >= 0.0 or gigabytes == float("inf"):
        raise ParameterError(f"ROCKIMPACT_EQUILIBRIA_GB must be a number of gigabytes >= 0, "
                             f"got {text!r} [GB]")
    return gigabytes * 1e9


def make_room(kept: Path, limit: float) -> list[Path]:
    """Delete the least recently used states of the cache folder beside ``kept`` (never it)
    so that they take at most ``limit`` [bytes] together with it: the newest that fit stay,
    every one older than the first that does not is deleted; returns those deleted."""
    kept = Path(kept)
    files = []
    for path in kept.parent.glob("equilibrium-*.h5"):
        try:
            stat = path.stat()
        except FileNotFoundError:  # deleted meanwhile by another process
            continue
        if path != kept:
            files.append((stat.st_mtime, path.name, stat.st_size, path))
    total = kept.stat().st_size
    deleted = []
    for _, _, size, path in sorted(files, reverse=True):
        if deleted or total + size > limit:
            path.unlink(missing_ok=True)
            deleted.append(path)
        else:
            total += size
    return deleted


def keep_equilibrium(key: str, state: dict, sim, scene_file: str = "",
                     seed: int = -1) -> Path | None:
    """Write ``state`` (a dict with ``sim`` and ``phase``) under ``key`` (a temporary name,
    then renamed: two workers may write the same state at once), then make room
    (:func:`make_room`, :func:`equilibria_limit`); returns the path, or None where the limit
    is 0 (nothing kept)."""
    from .checkpoint import write_checkpoint

    limit = equilibria_limit()
    if limit == 0.0:
        return None
    path = write_checkpoint(equilibrium_path(key), state, sim, scene_file, seed)
    make_room(path, limit)
    return path
