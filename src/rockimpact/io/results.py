"""One HDF5 file per run: every table, the scene that made it, its seed and the versions.

Layout::

    /attrs: rockimpact_version, numpy_version, numba_version, created, seed, scene (JSON)
    /<table>/<column>   1-D datasets, attribute "unit"
    /summary            attributes: the run's summary numbers
"""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

import h5py
import numpy as np


def _versions() -> dict:
    import numba
    import scipy

    from .. import __version__

    return {"rockimpact_version": __version__, "numpy_version": np.__version__,
            "scipy_version": scipy.__version__, "numba_version": numba.__version__}


def output_folder(path, results: tuple[str, ...], overwrite: bool = False,
                  option: str = "--out") -> Path:
    """The folder ``path`` made ready for a run, before any work: it must be a folder (or
    not exist yet), writable, and not hold the ``results`` of an earlier run unless
    ``overwrite``. Errors name the ``option`` the user gave the folder with."""
    from ..errors import ParameterError

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ParameterError(f"{option} {path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".rockimpact-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise ParameterError(f"{option} {path} cannot be written: {e.strerror or e}") from None
    earlier = sorted(name for name in results if (path / name).exists())
    if earlier and not overwrite:
        raise ParameterError(f"{option} {path} already holds {', '.join(earlier)} of an earlier "
                             "run; give another folder, or --overwrite to replace them")
    return path


def write_results(path, tables: dict, scene: dict, seed: int | None = None,
                  summary: dict | None = None) -> Path:
    """Write ``tables`` ({name: Table}) with the ``scene`` (a JSON-able dict), ``seed`` and
    ``summary`` (numbers) into the HDF5 file ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        for k, v in _versions().items():
            f.attrs[k] = v
        f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat()
        f.attrs["scene"] = json.dumps(scene, sort_keys=True, default=float)
        f.attrs["seed"] = -1 if seed is None else int(seed)
        for name, table in tables.items():
            group = f.create_group(name)
            for column, values in table.as_dict().items():
                ds = group.create_dataset(column, data=values)
                ds.attrs["unit"] = table.units.get(column, "")
        group = f.create_group("summary")
        for k, v in (summary or {}).items():
            group.attrs[k] = v
    return path


def read_results(path) -> dict:
    """{"attrs", "scene", "summary", <table>: {column: array}} of a results file."""
    out = {}
    with h5py.File(path, "r") as f:
        out["attrs"] = dict(f.attrs)
        out["scene"] = json.loads(f.attrs["scene"])
        out["summary"] = dict(f["summary"].attrs)
        for name, group in f.items():
            if name != "summary":
                out[name] = {c: group[c][()] for c in group}
    return out
