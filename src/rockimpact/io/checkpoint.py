"""Checkpoints: the whole state of a run, written every T of simulated time (an impact's) or
of wall-clock time (a pluviation's), from which the run continues to the result the
uninterrupted run gives, bit for bit on the same machine, backend and thread count.

Layout of ``checkpoint.h5``::

    /attrs      the provenance of :func:`rockimpact.io.results.provenance`, created, phase
                (where the run stood: "equilibrium", stage iii, "impact", or
                "pluviation", a stratum's deposition), time [s],
                step, threads, threading_layer, backend, seed, scene_file (TOML)
    /grains/    position [m], velocity [m/s], angular_velocity [rad/s]: readable copies
    /state      the state itself, a Python pickle (bytes): the Simulation (grains, contact
                list and springs, block, walls, far-field fields, dashpots and geostatic
                reactions, the law, clocks, ledgers, operations and their triggers, the
                recorders and their tables) and the run's context (the scene, the stages'
                reports, what the impact's report counts from; a pluviation's cache key,
                seed, settling threshold and the work's seconds so far)

A pickle runs code when it is read: read only checkpoints you wrote. The file is written
under a temporary name and renamed, so a crash while writing leaves the previous checkpoint
whole.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import importlib
import io
import pickle
import types
import warnings
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from ..errors import ParameterError
from ..roles import Recorder
from ..triggers import Every, WallClock
from .atomic import written_whole


class UnreadableCheckpoint(ParameterError):
    """A checkpoint holds no state this run can go on from: gone, cut short, not HDF5,
    pickled by code whose classes have changed since, or another run's."""


class _Pickler(pickle.Pickler):
    """Pickles what the components hold of the code by name: the kernel modules (their
    backends), a law's compiled force kernels, compiled functions of a module. (Numba
    pickles a compiled function by value, and one read back compiles again, for seconds to
    minutes; by name, it is the one this process has, or loads from Numba's cache.) Notes
    in ``modules`` the modules of the code it names (classes, functions, modules, compiled
    functions): their code is not in the pickle, whoever reads it gets theirs of then."""

    def __init__(self, file, **kwargs):
        super().__init__(file, **kwargs)
        self.modules = set()

    def reducer_override(self, obj):
        from numba.core.dispatcher import Dispatcher

        from ..dem import kernels

        if isinstance(obj, types.ModuleType):
            self.modules.add(obj.__name__)
            return importlib.import_module, (obj.__name__,)
        if isinstance(obj, kernels.ContactKernels) and kernels.for_law_class(obj.law_class) is obj:
            return kernels.for_law_class, (obj.law_class,)
        if isinstance(obj, Dispatcher):
            module, name = obj.py_func.__module__, obj.py_func.__name__
            if getattr(importlib.import_module(module), name, None) is obj:
                self.modules.add(module)
                return _module_attribute, (module, name)
        if isinstance(obj, (type, types.FunctionType, types.BuiltinFunctionType)):
            self.modules.add(getattr(obj, "__module__", None) or "")
        return NotImplemented


def _module_attribute(module: str, name: str):
    return getattr(importlib.import_module(module), name)


def pickled(state: dict) -> tuple[bytes, set]:
    """``state`` pickled as a checkpoint holds it, and the modules of the classes and
    functions it names."""
    buffer = io.BytesIO()
    pickler = _Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.dump(state)
    return buffer.getvalue(), pickler.modules


def write_checkpoint(path, state: dict, sim, scene_file: str = "", seed: int = -1,
                     blob: bytes | None = None) -> Path:
    """Write ``state`` (a dict that holds ``sim`` and whatever the run needs to go on) to
    ``path`` (``blob``: the state already :func:`pickled`); returns the path."""
    from ..parallel import threading_report
    from .results import provenance

    if blob is None:
        blob, _ = pickled(state)
    path = Path(path)
    with written_whole(path) as tmp, h5py.File(tmp, "w") as f:
        report = threading_report()
        attrs = {**provenance(), "created": _dt.datetime.now(_dt.timezone.utc).isoformat(),
                 "phase": state.get("phase", ""), "time": float(sim.time), "step": int(sim.step),
                 "threads": report["threads"], "threading_layer": report["threading_layer"],
                 "backend": sim.backend, "seed": int(seed), "scene_file": scene_file}
        f.attrs.update(attrs)
        p = sim.particles
        for name in ("position", "velocity", "angular_velocity"):
            f.create_dataset(f"grains/{name}", data=getattr(p, name))
        f.create_dataset("state", data=np.frombuffer(blob, dtype=np.uint8))
    return path


def read_checkpoint(path) -> tuple[dict, dict]:
    """(state, attrs) of a checkpoint written by :func:`write_checkpoint`, or a
    :class:`UnreadableCheckpoint` (a ParameterError) that names the file and what is
    wrong with it."""
    path = Path(path)
    if not path.is_file():  # (gone since it was looked for: removed by another process)
        raise UnreadableCheckpoint(f"checkpoint {path}: " + ("not a file" if path.exists()
                                                             else "no such file"))
    try:
        with h5py.File(path, "r") as f:
            attrs = dict(f.attrs)
            blob = f["state"][()].tobytes()
        state = pickle.loads(blob)
    except Exception as error:  # noqa: BLE001 - whatever unpickling raises, said as such
        raise UnreadableCheckpoint(f"checkpoint {path} cannot be read as a rockimpact "
                                   f"checkpoint ({type(error).__name__}: {error})") from None
    if not isinstance(state, dict) or "sim" not in state or "phase" not in state:
        raise UnreadableCheckpoint(f"checkpoint {path} holds no run's state")
    return state, attrs


def read_checkpoint_attrs(path, given_as: str = "checkpoint") -> dict:
    """The attributes of a checkpoint (its scene file, phase, time, ...), without its
    state, or a ParameterError that names the file (and the option ``given_as``)."""
    try:
        with h5py.File(path, "r") as f:
            if "state" not in f:
                raise KeyError("no state")
            return dict(f.attrs)
    except (OSError, KeyError) as error:
        raise ParameterError(f"{given_as} {path} is not a checkpoint written by "
                             f"--checkpoint-every ({type(error).__name__}: {error})") from None


#: What a checkpoint interval may count
CLOCKS = ("simulated", "wall")


def warn_if_not_bit_for_bit(attrs: dict) -> None:
    """Say where the run that goes on from a checkpoint (its ``attrs``) cannot be the
    uninterrupted run's bit for bit: other threads, code or machine."""
    from ..parallel import threading_report
    from .results import provenance

    now = {**provenance(), **threading_report()}
    differ = [f"{k} {attrs.get(k)!r} there, {now[k]!r} here"
              for k in ("threads", "git_commit", "cpu", "numba_version", "numpy_version")
              if attrs.get(k) != now[k]]
    if differ:
        warnings.warn(f"checkpoint of step {attrs.get('step')}: {'; '.join(differ)}: the run "
                      "goes on, but its result may differ from the uninterrupted run's in the "
                      "last bits (and more, through the packing's chaos)", RuntimeWarning,
                      stacklevel=3)


def drop_checkpointers(sim) -> None:
    """Take every checkpointer off ``sim`` (one read from a checkpoint still writes to the
    path it came from)."""
    sim.recorders[:] = [r for r in sim.recorders if not isinstance(r, Checkpointer)]


class Checkpointer(Recorder):
    """Writes a checkpoint of ``sim`` with the run's ``context`` to ``path`` every
    ``every`` [s] from now, of simulated time or of wall-clock time. It must be the last
    recorder, so that the state it saves has every other recorder's sample of the step (the
    run's stop criterion is asked after the recorders: a run that goes on from the
    checkpoint asks it first).

    Parameters
    ----------
    sim : Simulation
    path : str or Path
    every : float
        [s] of simulated time, or of wall-clock time if ``clock`` is "wall".
    context : dict
        What the run needs besides ``sim`` to go on (its phase, its stop criterion, ...).
    scene_file, seed
        Stored as attributes, to be read without unpickling.
    clock : {"simulated", "wall"}
        Which time ``every`` counts.
    best_effort : bool
        A write that fails (the disk full, a state that cannot be pickled) warns and the
        run goes on, instead of stopping it: for a checkpoint kept as a safety net (a
        pluviation's), not one the user asked for.
    """

    def __init__(self, sim, path, every: float, context: dict, scene_file: str = "",
                 seed: int = -1, clock: str = "simulated", best_effort: bool = False):
        from ..errors import check_positive

        check_positive("checkpoint interval", every, "s")
        if clock not in CLOCKS:
            raise ParameterError(f"checkpoint clock must be one of {CLOCKS}, got {clock!r}")
        self.sim, self.path, self.context = sim, Path(path), context
        self.scene_file, self.seed = scene_file, seed
        self.trigger = (Every(seconds=float(every), start=sim.time) if clock == "simulated"
                        else WallClock(float(every)))
        self.best_effort = bool(best_effort)
        self.written = 0

    def record(self, snapshot) -> None:
        try:
            write_checkpoint(self.path, {"sim": self.sim, **self.context}, self.sim,
                             self.scene_file, self.seed)
        except (OSError, pickle.PicklingError) as error:
            if not self.best_effort:
                raise
            warnings.warn(f"the checkpoint {self.path} could not be written at step "
                          f"{self.sim.step} ({type(error).__name__}: {error}); the run goes "
                          "on without it", RuntimeWarning, stacklevel=2)
            return
        self.written += 1


@dataclass(frozen=True)
class Checkpoints:
    """Where a run writes its checkpoint (``path``, replaced each time) and how often
    (``every`` [s] of simulated time, or of wall-clock time if ``clock`` is "wall");
    ``best_effort``: a write that fails warns instead of stopping the run
    (:class:`Checkpointer`)."""

    path: Path
    every: float
    clock: str = "simulated"
    best_effort: bool = False


@contextlib.contextmanager
def checkpointing(sim, checkpoints: Checkpoints | None, context: dict, scene_file: str = "",
                  seed: int = -1):
    """``sim`` writes ``checkpoints`` with ``context`` while inside (nothing if None); a
    checkpointer it already holds (it was read from a checkpoint) is dropped first."""
    drop_checkpointers(sim)
    if checkpoints is None:
        yield None
        return
    recorder = Checkpointer(sim, checkpoints.path, checkpoints.every, context, scene_file, seed,
                            checkpoints.clock, checkpoints.best_effort)
    sim.recorders.append(recorder)
    try:
        yield recorder
    finally:
        if recorder in sim.recorders:  # not dropped inside
            sim.recorders.remove(recorder)
