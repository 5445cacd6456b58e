"""One HDF5 file per run: every table, the scene that made it, its seed and the versions.

Layout::

    /attrs: rockimpact_version, git_commit, python_version, numpy_version, scipy_version,
            numba_version, cpu (Numba's target: a packing depends on it), created, seed,
            scene (JSON, SI), scene_units (JSON), scene_file (the scene.toml written
            beside it, theta0 in degrees: ImpactScene.from_dict(tomllib.loads(...))),
            and what the caller adds (a campaign: its run key, model and point)
    /<table>/<column>   1-D datasets, attribute "unit"
    /summary            attributes: the run's summary numbers; its attribute "units" (JSON)
                        gives the unit of each
"""

from __future__ import annotations

import datetime as _dt
import functools
import json
import platform
import subprocess
from pathlib import Path

import h5py
import numpy as np


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The commit of the rockimpact checkout that runs ("+dirty" if it has uncommitted
    changes), or "unknown" for an installed copy."""
    here = Path(__file__).resolve().parent
    try:
        def git(*args):
            return subprocess.run(["git", "-C", str(here), *args], capture_output=True,
                                  text=True, timeout=10, check=True).stdout.strip()

        commit = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")


def provenance() -> dict:
    """What made a result: versions, the commit, the Python and the CPU the kernels were
    compiled for."""
    import numba
    import scipy

    from .. import __version__

    try:
        import llvmlite.binding as llvm

        cpu = numba.config.CPU_NAME or llvm.get_host_cpu_name()
    except (ImportError, AttributeError):
        cpu = "unknown"
    return {"rockimpact_version": __version__, "git_commit": git_commit(),
            "python_version": platform.python_version(), "numpy_version": np.__version__,
            "scipy_version": scipy.__version__, "numba_version": numba.__version__,
            "cpu": f"{platform.machine()} {cpu}"}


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


def flat(summary: dict, prefix: str = "") -> dict:
    """A nested summary as flat HDF5 attributes ("stratum.k0"; None as NaN)."""
    out = {}
    for k, v in summary.items():
        if isinstance(v, dict):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = float("nan") if v is None else v
    return out


def write_results(path, tables: dict, scene: dict, seed: int | None = None,
                  summary: dict | None = None, scene_units: dict | None = None,
                  summary_units: dict | None = None, scene_file: str = "",
                  attrs: dict | None = None) -> Path:
    """Write ``tables`` ({name: Table}) with the ``scene`` (a JSON-able dict, its units
    ``scene_units``, and the text of the scene file that makes it), ``seed``, ``summary``
    (numbers, their units ``summary_units``) and further file ``attrs`` into the HDF5 file
    ``path``; returns the path. The file is written under a temporary name and renamed, so
    that ``path`` is never a file cut short (:func:`~rockimpact.io.atomic.written_whole`)."""
    from .atomic import written_whole

    path = Path(path)
    with written_whole(path) as tmp, h5py.File(tmp, "w") as f:
        for k, v in {**provenance(), **(attrs or {})}.items():
            f.attrs[k] = v
        f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat()
        f.attrs["scene"] = json.dumps(scene, sort_keys=True, default=float)
        f.attrs["scene_units"] = json.dumps(scene_units or {}, sort_keys=True)
        f.attrs["scene_file"] = scene_file
        f.attrs["seed"] = -1 if seed is None else int(seed)
        for name, table in tables.items():
            group = f.create_group(name)
            for column, values in table.as_dict().items():
                ds = group.create_dataset(column, data=values)
                ds.attrs["unit"] = table.units.get(column, "")
        group = f.create_group("summary")
        for k, v in (summary or {}).items():
            group.attrs[k] = v
        group.attrs["units"] = json.dumps(summary_units or {}, sort_keys=True)
    return path


def read_results(path) -> dict:
    """{"attrs", "scene", "summary", <table>: {column: array}} of a results file."""
    out = {}
    with h5py.File(path, "r") as f:
        out["attrs"] = dict(f.attrs)
        out["scene"] = json.loads(f.attrs["scene"])
        out["summary"] = {k: v for k, v in f["summary"].attrs.items() if k != "units"}
        out["summary_units"] = json.loads(f["summary"].attrs.get("units", "{}"))
        out["scene_units"] = json.loads(f.attrs.get("scene_units", "{}"))
        for name, group in f.items():
            if name != "summary":
                out[name] = {c: group[c][()] for c in group}
    return out


def read_summary(path, attrs=()) -> tuple[dict, dict, dict]:
    """(summary, its units, the file attributes named in ``attrs``) of a results file,
    without its tables."""
    with h5py.File(path, "r") as f:
        group = f["summary"].attrs
        summary = {k: _plain(v) for k, v in group.items() if k != "units"}
        made = {k: _plain(f.attrs[k]) for k in attrs if k in f.attrs}
        return summary, json.loads(group.get("units", "{}")), made


def _plain(value):
    """An HDF5 attribute as a Python number, bool or text."""
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_table(path, name: str) -> dict:
    """{column: array} of the table ``name`` of a results file."""
    with h5py.File(path, "r") as f:
        return {c: f[name][c][()] for c in f[name]}
