"""Stage iii's end, kept: the coupled impact's joint relaxation of the grains and the far
field (the paper's stage iii) reads nothing of the launch, so the runs of one stratum and one
set of settings that differ only in H, theta0 or what they record start from the same state.

The state at the step that ends stage iii is a checkpoint (:mod:`rockimpact.io.checkpoint`)
in the cache folder (:func:`~rockimpact.io.packings.cache_folder`), named
``equilibrium-<key>.h5``. The key is the SHA-256 of everything the state depends on: what
the caller hands in (the scene's values that stage iii reads, the stratum, the backend, the
thread count and layer) and the code, i.e. every source file of rockimpact as it was when
rockimpact was imported, and the versions of Python, NumPy, SciPy, Numba and scikit-fem, and
the CPU. A run that reads it therefore gives the tables of the run that wrote it, bit for
bit, and any edit of the code starts afresh. A state whose pickle names classes or
functions of other code (a user's contact law or far field, defined in a script) is not
kept: their code is not in the key. A file that cannot be read is named in a warning, set
aside as ``<name>.unreadable`` and computed again.

A state takes about 170 MB for the paper's 4 m cube (141k grains, 20k elements), 9 MB at
the demo's scale. ``$ROCKIMPACT_EQUILIBRIA_GB`` gigabytes (2 by default; 0 keeps none) bound
the kept states: once one is written, the least recently used others are deleted until all
fit (the one just written stays, whatever its size).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import warnings
from pathlib import Path

import numpy as np

from .packings import _set_aside, cache_folder

#: The packages whose classes and functions a kept state may name: rockimpact (its files are
#: in the key), the libraries whose versions are, and Python's own.
TRUSTED_PACKAGES = frozenset({"rockimpact", "numpy", "scipy", "skfem", "numba", "llvmlite",
                              "h5py", "meshio"}) | frozenset(sys.stdlib_module_names)


def sources_digest(root) -> str:
    """SHA-256 of the Python files under ``root``: their paths (relative) and bytes."""
    root = Path(root)
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


#: rockimpact's sources as this process imported them (an edit made later is not the code
#: that runs; this module is imported with the package).
SOURCES = sources_digest(Path(__file__).resolve().parent.parent)


def code_digest() -> str:
    """SHA-256 of rockimpact's sources (:data:`SOURCES`), the versions and CPU of
    :func:`~rockimpact.io.results.provenance` (its commit left out: the sources say more,
    uncommitted edits included) and scikit-fem's version."""
    import skfem

    from .results import provenance

    facts = {k: v for k, v in provenance().items() if k != "git_commit"}
    facts.update(sources=SOURCES, skfem_version=getattr(skfem, "__version__", ""))
    return hashlib.sha256(json.dumps(facts, sort_keys=True).encode()).hexdigest()


def grains_digest(packing) -> str:
    """SHA-256 of a packing's grains: positions, velocities, radii, masses, inertias, flags
    and ids."""
    digest = hashlib.sha256()
    for name in ("position", "velocity", "angular_velocity", "radius", "mass", "inertia",
                 "flags", "ids"):
        digest.update(np.ascontiguousarray(getattr(packing, name)).tobytes())
    return digest.hexdigest()


def equilibrium_key(settings: dict, packing, backend: str, threads: int) -> str:
    """The key of stage iii's end under ``settings`` (a JSON-able dict of what it reads,
    the stratum's facts among them), for the grains of ``packing``, the kernels' ``backend``
    and ``threads`` (and the threading layer asked for)."""
    import numba

    text = json.dumps({"settings": settings, "grains": grains_digest(packing),
                       "backend": backend, "threads": int(threads),
                       "layer": str(numba.config.THREADING_LAYER), "code": code_digest()},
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
    except ParameterError as error:
        try:
            if path.exists():  # (another process may have made room meanwhile)
                _set_aside(path, error)
        except FileNotFoundError:
            pass
        return None
    try:
        os.utime(path)
    except FileNotFoundError:  # deleted since it was read: the state read is whole
        pass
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


def _size_and_age(path: Path):
    try:
        stat = path.stat()
    except FileNotFoundError:  # deleted meanwhile by another process
        return None
    return stat.st_size, stat.st_mtime


def make_room(kept: Path, limit: float) -> list[Path]:
    """Delete the least recently used states of the cache folder beside ``kept`` (never it;
    states set aside as unreadable count too) so that they take at most ``limit`` [bytes]
    together with it: the newest that fit stay, every one older than the first that does not
    is deleted; returns those deleted."""
    kept = Path(kept)
    files = []
    for path in kept.parent.glob("equilibrium-*"):
        facts = _size_and_age(path)
        if path != kept and not path.name.endswith(".part") and facts is not None:
            files.append((facts[1], path.name, facts[0], path))
    total = (_size_and_age(kept) or (0, 0))[0]
    deleted = []
    for _, _, size, path in sorted(files, reverse=True):
        if deleted or total + size > limit:
            path.unlink(missing_ok=True)
            deleted.append(path)
        else:
            total += size
    return deleted


def foreign_modules(modules) -> list[str]:
    """The modules among ``modules`` outside :data:`TRUSTED_PACKAGES`."""
    return sorted(m for m in modules if m.split(".")[0] not in TRUSTED_PACKAGES)


def keep_equilibrium(key: str, state: dict, sim, scene_file: str = "",
                     seed: int = -1) -> Path | None:
    """Write ``state`` (a dict with ``sim`` and ``phase``) under ``key`` (a temporary name,
    then renamed: two workers may write the same state at once), then make room
    (:func:`make_room`, :func:`equilibria_limit`); returns the path, or None where nothing
    was kept: the limit is 0, the state names code outside :data:`TRUSTED_PACKAGES` or
    cannot be pickled by name (as for a checkpoint), or the file could not be written (said
    in a warning: the run goes on)."""
    import pickle

    from .checkpoint import pickled, write_checkpoint

    limit = equilibria_limit()
    if limit == 0.0:
        return None
    try:
        blob, modules = pickled(state)
    except (pickle.PicklingError, AttributeError, TypeError):  # a class of a script's own
        return None
    if foreign_modules(modules):
        return None
    path = equilibrium_path(key)
    try:
        write_checkpoint(path, state, sim, scene_file, seed, blob=blob)
        make_room(path, limit)
    except OSError as error:
        warnings.warn(f"the end of stage iii is not kept in {path} ({type(error).__name__}: "
                      f"{error}); the run goes on", RuntimeWarning, stacklevel=2)
        return None
    return path
