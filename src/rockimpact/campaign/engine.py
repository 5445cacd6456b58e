"""A campaign on Dask: pluviations as tasks of their own (one per distinct stratum, shared
through the stratum cache), the stages iii that several runs share (one task each, kept in
that cache), then every run that has no file yet, each a task retried alone if it or its
worker fails.

By default the cluster is a ``distributed.LocalCluster`` of worker processes, one task at a
time each, with ``cores // workers`` Numba threads and passive OpenMP waits
(:func:`rockimpact.parallel.worker_environment`): no thread spins on a core another worker
needs. ``scheduler`` runs on an existing cluster instead (its workers must see the campaign
folder and the stratum cache at the same paths, and should be started with the same
environment; docs/campaigns.rst shows dask-jobqueue on SLURM).
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ParameterError
from . import tasks
from .spec import Campaign, Run


@dataclass
class Outcome:
    """What one execution did.

    Attributes
    ----------
    done, ran : list of str
        Runs found finished on disk (skipped), and runs finished now.
    restarted : dict
        {key: step} of the runs that went on from a checkpoint.
    failed : dict
        {key: error} of runs that failed (after their retries).
    pluviated : list of str
        Strata prepared now (pluviated, or their P-wave speed measured; cache keys).
    equilibria : list of str
        The ends of stage iii kept now for the runs that share them (their keys,
        :mod:`rockimpact.io.equilibria`).
    interrupted : bool
        Ctrl-C stopped it (every finished run is kept).
    workers, threads_per_worker : int
        The cluster (threads: Numba threads per worker; 0 if the cluster is not ours).
    scheduler : str
        The scheduler's address ("" where no cluster was needed).
    seconds : float
        [s].
    """

    done: list = field(default_factory=list)
    ran: list = field(default_factory=list)
    restarted: dict = field(default_factory=dict)
    failed: dict = field(default_factory=dict)
    pluviated: list = field(default_factory=list)
    equilibria: list = field(default_factory=list)
    interrupted: bool = False
    workers: int = 0
    threads_per_worker: int = 0
    scheduler: str = ""
    seconds: float = 0.0


@dataclass
class Plan:
    """The runs to do, the strata to pluviate first, and the stages iii that several runs to
    do share (run once, before them), before any work."""

    done: list
    todo: list
    strata: dict  # cache key -> the scenes of its runs, one per law
    equilibria: dict = field(default_factory=dict)  # group -> the scene of its first run

    def describe(self, campaign: Campaign) -> str:
        """What the campaign will do, in a line: its runs, those done, the strata to
        pluviate first and roughly how long the largest takes."""
        points = len(campaign.points)
        packings = "seed swept" if campaign.seeds is None else f"{len(campaign.seeds)} packing(s)"
        text = (f"campaign: {len(self.done) + len(self.todo)} runs ({points} point(s), {packings}, models "
                f"{', '.join(campaign.models)}); {len(self.done)} done, {len(self.todo)} to run")
        if self.strata:
            from ..io.packings import goes_on

            grains, seconds = zip(*(s[0].pluviation().estimate(s[0].seed)
                                    for s in self.strata.values()))
            took = f"{max(seconds) / 60:.0f} min" if max(seconds) >= 90 else f"{max(seconds):.0f} s"
            going_on = sum(goes_on(s[0].pluviation(), s[0].seed) for s in self.strata.values())
            text += (f"; {len(self.strata)} {'stratum' if len(self.strata) == 1 else 'strata'} "
                     f"to pluviate (or measure) first (the largest about {max(grains):,} "
                     f"grains, roughly {took} on two cores"
                     + (f"; {going_on} going on from the checkpoint of an interrupted "
                        "pluviation" if going_on else "") + ")")
        if self.equilibria:
            text += (f"; stage iii run once for each of {len(self.equilibria)} group(s) of runs "
                     "that share a stratum and settings")
        return text


def plan(campaign: Campaign, folder) -> Plan:
    """Which runs of ``campaign`` have a file in ``folder`` and which not (a finished run's
    checkpoint is spent: deleted); the strata the latter need that the cache lacks, or
    lacks the P-wave speed of under one of their laws."""
    from ..io.equilibria import equilibria_limit
    from ..scenes.impact.stages import equilibrium_may_be_kept, stratum_is_ready

    shared = equilibria_limit() > 0.0  # (0: nothing kept, nothing to share)
    done, todo, strata = [], [], {}
    for run in campaign.runs():
        finished = tasks.run_path(folder, run.key).exists()
        (done if finished else todo).append(run)
        if finished:
            tasks.checkpoint_path(folder, run.key).unlink(missing_ok=True)
    groups = {}
    for run in todo:
        if run.model != "dem-fe":
            continue
        if equilibrium_may_be_kept(run.scene):
            groups.setdefault(_equilibrium_group(run.scene), []).append(run.scene)
        if not stratum_is_ready(run.scene):
            laws = strata.setdefault(_stratum_key(run.scene), {})
            laws.setdefault(str(run.scene.law), run.scene)
    return Plan(done, todo, {k: list(v.values()) for k, v in strata.items()},
                {g: scenes[0] for g, scenes in groups.items() if shared and len(scenes) > 1})


def _stratum_key(scene) -> str:
    from ..io.packings import cache_key

    return cache_key(scene.pluviation().parameters(), scene.seed)


def _equilibrium_group(scene) -> str:
    """The runs whose stage iii is the same: their stratum and settings
    (:func:`~rockimpact.scenes.impact.stages.equilibrium_settings`)."""
    from ..io.packings import cache_key
    from ..scenes.impact.stages import equilibrium_settings

    return cache_key(equilibrium_settings(scene), scene.seed)


def execute(campaign: Campaign, folder, workers: int | None = None,
            scheduler: str | None = None, progress: bool = True, say=None) -> Outcome:
    """Run every run of ``campaign`` that ``folder`` lacks; ``workers`` processes of a local
    cluster (default: one per core, at most one per run) or the cluster at ``scheduler``.
    ``say`` prints what happens (stderr by default)."""
    from ..io.packings import cache_folder

    say = say or _stderr
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers
                                or workers < 1):
        raise ParameterError(f"workers must be a whole number >= 1, got {workers!r} [-]")
    folder = Path(folder)
    (folder / "runs").mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    todo = plan(campaign, folder)
    say(todo.describe(campaign))
    outcome = Outcome(done=[r.key for r in todo.done])
    if not todo.todo:
        return outcome
    cache = str(cache_folder())
    dem_fe = sum(run.model == "dem-fe" for run in todo.todo)  # BIMPAM's take milliseconds
    try:
        with _sigterm_as_ctrl_c(), \
                _client(scheduler, workers, max(1, dem_fe), cache, outcome, say) as client:
            say(f"campaign: {outcome.workers} worker(s)"
                + (f" x {outcome.threads_per_worker} Numba thread(s)"
                   if outcome.threads_per_worker else "")
                + f", scheduler {outcome.scheduler}"
                + (f", dashboard {client.dashboard_link}" if _has_dashboard(client) else "")
                + f"; each run's progress in {folder / 'logs'}")
            _submit_and_wait(client, todo, campaign.checkpoint_every, folder, cache, outcome,
                             progress, say)
    except KeyboardInterrupt:  # while the cluster started or closed
        outcome.interrupted = True
        say("campaign: interrupted; every finished run is kept, rerun the same command to do "
            "the rest")
    outcome.seconds = time.perf_counter() - start
    return outcome


@contextlib.contextmanager
def _sigterm_as_ctrl_c():
    """Inside, SIGTERM (``kill``, a batch system's time limit) stops the campaign as Ctrl-C
    does: its tasks cancelled, the cluster closed, every finished run kept and the tables
    written (a run's or a pluviation's checkpoint is where the next one goes on); a process
    started in the background ignores SIGINT, so this is how it is stopped."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    before = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


def _has_dashboard(client) -> bool:
    """Whether the cluster serves Dask's dashboard (it needs bokeh)."""
    try:
        return bool(client.scheduler_info().get("services", {}).get("dashboard"))
    except Exception:  # noqa: BLE001 - an old scheduler: no dashboard said
        return False


def _submit_and_wait(client, todo: Plan, every: float | None, folder: Path, cache: str,
                     outcome: Outcome, progress: bool, say) -> None:
    """Submit the stratum tasks, then the shared stages iii (each after its stratum's task),
    then the runs (each after its stage iii's task, or its stratum's; checkpoints every
    ``every`` [s]), and gather them as they finish."""
    from distributed import as_completed
    from tqdm import tqdm

    threads = outcome.threads_per_worker or None  # ours; another cluster's are its own
    strata = {key: client.submit(tasks.prepare_stratum, scenes, cache, threads,
                                 key=f"stratum-{key}", retries=1, priority=10, pure=False)
              for key, scenes in todo.strata.items()}
    # below the runs': a worker takes the runs a finished stage iii made ready before it
    # starts another (depth first: a kept state is read before others push it out)
    equilibria = {group: client.submit(tasks.prepare_equilibrium, scene, cache,
                                       strata.get(_stratum_key(scene)), threads,
                                       key=f"equilibrium-{group}", priority=-1, pure=False)
                  for group, scene in todo.equilibria.items()}
    futures = {}
    for run in todo.todo:
        after = None
        if run.model == "dem-fe":
            after = (equilibria.get(_equilibrium_group(run.scene))
                     or strata.get(_stratum_key(run.scene)))
        futures[client.submit(tasks.run, run, str(folder), cache, after, every, threads,
                              key=run.key, retries=1, pure=False)] = run
    bar = tqdm(total=len(futures) + len(todo.done), initial=len(todo.done), unit="run",
               desc="campaign", disable=not progress)
    try:
        for future in as_completed(futures):
            run = futures[future]
            try:
                done = future.result()
                outcome.ran.append(run.key)
                if done["restarted_at_step"] >= 0:
                    outcome.restarted[run.key] = done["restarted_at_step"]
                for text in done["warnings"]:
                    bar.write(f"campaign: run {run.key} ({_point(run)}): {text}", file=sys.stderr)
            except Exception as error:  # noqa: BLE001 - reported, the others go on
                outcome.failed[run.key] = f"{type(error).__name__}: {error}"
                bar.write(f"campaign: run {run.key} ({_point(run)}) failed: "
                          f"{outcome.failed[run.key]}", file=sys.stderr)
            bar.update()
    except KeyboardInterrupt:
        outcome.interrupted = True
        client.cancel(list(futures) + list(strata.values()) + list(equilibria.values()))
    finally:
        bar.close()
    if outcome.interrupted:
        say(f"campaign: interrupted; every finished run is kept ({len(outcome.ran)} of them "
            "finished now), rerun the same command to do the rest")
    outcome.pluviated = [k for k, f in strata.items() if f.status == "finished"]
    for future in equilibria.values():
        if future.status == "finished":
            done = future.result()
            outcome.equilibria += [done["key"]] if done["key"] else []
            for text in done["warnings"]:
                say(f"campaign: {text}")


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int | None, runs: int, cache: str,
            outcome: Outcome, say):
    """A Dask client of the cluster at ``scheduler``, or of a local cluster sized to this
    machine; closed on the way out."""
    from distributed import Client, LocalCluster

    from ..parallel import available_cores, worker_environment

    if scheduler:
        with Client(scheduler) as client:
            outcome.scheduler = scheduler
            outcome.workers = len(client.scheduler_info().get("workers", {}))
            yield client
        return
    cores = available_cores()
    n = int(workers) if workers else max(1, min(cores, runs))
    if n > cores:
        say(f"campaign: {n} workers on {cores} cores: each has one Numba thread, and they "
            "share the cores (passive OpenMP waits: none spins)")
    env = {**worker_environment(n, cores), "ROCKIMPACT_CACHE": cache}
    outcome.workers, outcome.threads_per_worker = n, int(env["NUMBA_NUM_THREADS"])
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, env=env,
                      dashboard_address=":0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        outcome.scheduler = cluster.scheduler_address
        client.register_plugin(_leave_interrupts_to_the_client())
        client.register_plugin(_numba_reads_the_worker_environment())
        yield client


def _numba_reads_the_worker_environment():
    """A worker plugin: Numba's configuration read again from the worker's environment
    (its ``NUMBA_NUM_THREADS``), and its threads launched as many, before any task runs.

    A local worker is spawned with the client's environment and gets the cluster's (the
    threads :func:`~rockimpact.parallel.worker_environment` gives it) only once it runs;
    by then it has imported the client's main module, and with it Numba, when that is
    ``rockimpact``'s command line. Numba's threads would then be launched with the
    machine's count, and the next compilation (a kernel not in Numba's cache: a fresh
    clone) would stop the task: "Cannot set NUMBA_NUM_THREADS to a different value once
    the threads have been launched". (Numba keeps the count to launch in
    ``numba.np.ufunc.parallel.NUM_THREADS``, read once at its import.)"""
    from distributed.diagnostics.plugin import WorkerPlugin

    class ReadNumbaConfig(WorkerPlugin):
        name = "rockimpact-numba-threads"

        def setup(self, worker) -> None:
            import os
            import warnings

            from numba.core import config
            from numba.np.ufunc import parallel

            launched = getattr(parallel, "_is_initialized", None)
            if launched is False and hasattr(parallel, "NUM_THREADS"):
                config.reload_config()
                parallel.NUM_THREADS = config.NUMBA_NUM_THREADS
            elif str(getattr(parallel, "NUM_THREADS", "")) != os.environ.get("NUMBA_NUM_THREADS"):
                warnings.warn("this worker's Numba threads could not be set to its "
                              f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS')} "
                              "(launched already, or another Numba): a kernel it compiles "
                              "may stop its task", RuntimeWarning, stacklevel=2)

    return ReadNumbaConfig()


def _leave_interrupts_to_the_client():
    """A worker plugin: the local workers ignore Ctrl-C, which reaches every process of the
    terminal's group; the client cancels their tasks and closes the cluster itself."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class IgnoreInterrupts(WorkerPlugin):
        name = "rockimpact-ignore-sigint"

        def setup(self, worker) -> None:
            import signal
            import threading

            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    return IgnoreInterrupts()


def _point(run: Run) -> str:
    values = dict(run.point)
    if run.seed is not None:
        values["seed"] = run.seed
    return ", ".join(f"{k} = {v}" for k, v in values.items()) or "the base scene"


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)
