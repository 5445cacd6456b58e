"""Threading of the Numba kernels: the layer is chosen explicitly and reported.

Importing rockimpact sets ``NUMBA_THREADING_LAYER_PRIORITY`` to "omp tbb workqueue" unless
the user set it: OpenMP costs ~2 us per parallel region on two threads, TBB ~20 us and
workqueue ~150 us (docs/notes/dem_performance.md), which decides the speed of small steps.

OpenMP threads spin between regions. When more threads run than there are cores (two
processes of two threads on two cores), a spinning thread steals the core another needs:
a 160-element far field went from 0.26 to 0.9 ms a step here. Small kernels therefore run
in regions of one thread (:func:`at_most`), and a process that starts several workers gives
each ``cores // workers`` threads and passive waits (:func:`worker_environment`).
"""

from __future__ import annotations

import contextlib
import os

DEFAULT_PRIORITY = "omp tbb workqueue"


def configure() -> None:
    """Prefer OpenMP, then TBB, then workqueue, unless the environment already says."""
    os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", DEFAULT_PRIORITY)


def threading_report() -> dict:
    """{"threads", "threading_layer"}: the layer actually in use (after a parallel call)."""
    import numba

    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel region has run yet
        layer = "not started"
    return {"threads": numba.get_num_threads(), "threading_layer": layer}


def available_cores() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


@contextlib.contextmanager
def at_most(threads: int | None):
    """Run the Numba parallel regions inside with at most ``threads`` threads (None: as
    many as before)."""
    import numba

    if threads is None:
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(threads), before)))
    try:
        yield
    finally:
        numba.set_num_threads(before)


def worker_environment(workers: int, cores: int | None = None) -> dict:
    """Environment variables for each of ``workers`` processes sharing ``cores`` (all of
    this machine's by default): threads that never exceed the cores, and passive OpenMP
    waits (OMP_WAIT_POLICY=PASSIVE: 0.25 against 0.9 ms a step in the case above)."""
    cores = cores or available_cores()
    threads = str(max(1, cores // max(1, int(workers))))
    return {"NUMBA_NUM_THREADS": threads, "OMP_NUM_THREADS": threads,
            "OMP_WAIT_POLICY": "PASSIVE"}
